// Calibration library on plain inputs with known answers: board geometry and
// detection (orientation), Zhang intrinsics from exact projections, degenerate
// and too-few views, camera-to-camera registration, metric model fit,
// Umeyama + reprojection refinement, the versioned calibration directory.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "board_images.h"
#include "nirtrack/calibrate/board.h"
#include "nirtrack/calibrate/extrinsics.h"
#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/calibrate/store.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/geometry/msg_conversions.h"

using namespace nirtrack::calibrate;
using namespace nirtrack::calibrate::test;

TEST(Board, GeometryAndValidation) {
    BoardSpec b;
    EXPECT_TRUE(b.validate());
    EXPECT_EQ(b.object_points().size(), 90u);
    EXPECT_NEAR(b.corner(0, 0).x(), -22.5, 1e-12);
    EXPECT_NEAR(b.corner(9, 8).y(), 20.0, 1e-12);
    BoardSpec square;
    square.cols = square.rows = 9;
    EXPECT_FALSE(square.validate());
}

TEST(Board, DetectsCornersInAFixedOrientation) {
    BoardSpec spec;
    CameraModel cam = truth_camera();
    cam.width = 800;
    cam.height = 600;
    cam.cx = 399.5;
    cam.cy = 299.5;
    cam.fx = cam.fy = 2400;
    cam.distortion = {};
    // The same board turned by 180 degrees about its normal must still give
    // corner 0 at the board's (0,0) corner.
    for (double rz : {0.0, 180.0, 10.0}) {
        const Eigen::Isometry3d T = pose(0, 0, 250, 8, -6, rz);
        const auto img = render(spec, cam, T);
        const GrayView view{img.data(), cam.width, cam.height, cam.width};
        const BoardDetection d = detect_board(view, spec);
        ASSERT_TRUE(d.found) << d.why_not;
        const auto truth = project(cam, T, spec.object_points());
        double worst = 0;
        for (size_t k = 0; k < truth.size(); ++k) worst = std::max(worst, (truth[k] - d.corners[k]).norm());
        EXPECT_LT(worst, 0.5) << "rz " << rz;  // a 180-degree mix-up would be hundreds of pixels
    }
    std::vector<uint8_t> blank(800 * 600, 90);
    const BoardDetection none = detect_board(GrayView{blank.data(), 800, 600, 800}, spec);
    EXPECT_FALSE(none.found);
    EXPECT_FALSE(none.why_not.empty());
    EXPECT_FALSE(detect_board(GrayView{}, spec).found);
}

TEST(Intrinsics, ZhangRecoversTheCamera) {
    BoardSpec spec;
    const CameraModel truth = truth_camera();
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0, 0.05);
    std::vector<std::vector<Eigen::Vector2d>> views;
    for (const auto& p : view_poses()) {
        auto c = project(truth, p, spec.object_points());
        for (auto& q : c) q += Eigen::Vector2d(noise(rng), noise(rng));
        views.push_back(c);
    }
    auto r = calibrate_intrinsics(spec, views, truth.width, truth.height, IntrinsicsOptions{});
    ASSERT_TRUE(r) << r.message();
    EXPECT_NEAR(r->model.fx / truth.fx, 1.0, 0.002);
    EXPECT_NEAR(r->model.fy / truth.fy, 1.0, 0.002);
    EXPECT_NEAR(r->model.cx, truth.cx, 1.0);
    EXPECT_NEAR(r->model.cy, truth.cy, 1.0);
    EXPECT_NEAR(r->model.distortion[0], truth.distortion[0], 0.005);
    EXPECT_LT(r->model.rms_px, 0.1);
    EXPECT_EQ(r->model.views, 16);
}

TEST(Intrinsics, RefusesTooFewAndDegenerateViews) {
    BoardSpec spec;
    const CameraModel truth = truth_camera();
    std::vector<std::vector<Eigen::Vector2d>> views;
    for (int k = 0; k < 3; ++k)
        views.push_back(project(truth, pose(10 * k, 0, 250, 10 * k, 0, 0), spec.object_points()));
    auto few = calibrate_intrinsics(spec, views, truth.width, truth.height, IntrinsicsOptions{});
    ASSERT_FALSE(few);
    EXPECT_NE(few.message().find("too few views"), std::string::npos);
    views.clear();
    for (int k = 0; k < 8; ++k)
        views.push_back(
            project(truth, pose(-40 + 10 * k, 5 * (k % 2), 250, 0, 0, 5 * k), spec.object_points()));
    auto flat = calibrate_intrinsics(spec, views, truth.width, truth.height, IntrinsicsOptions{});
    ASSERT_FALSE(flat);
    EXPECT_NE(flat.message().find("degenerate"), std::string::npos) << flat.message();
    views.push_back(std::vector<Eigen::Vector2d>(90, Eigen::Vector2d(NAN, 0)));
    EXPECT_FALSE(calibrate_intrinsics(spec, views, truth.width, truth.height, IntrinsicsOptions{}));
}

TEST(Intrinsics, CollectorKeepsOnlyStillNewViews) {
    BoardSpec spec;
    const CameraModel cam = truth_camera();
    ViewCollector c(spec, cam.width, cam.height, cam, CollectOptions{});
    BoardDetection a;
    a.found = true;
    a.corners = project(cam, pose(0, 0, 250, 0, 0, 0), spec.object_points());
    std::string why;
    EXPECT_FALSE(c.offer(a, BoardDetection{}, &why));  // no previous frame: stillness unknown
    EXPECT_TRUE(c.offer(a, a, &why)) << why;
    EXPECT_FALSE(c.offer(a, a, &why));
    EXPECT_NE(why.find("too close"), std::string::npos);
    BoardDetection tilted = a;
    tilted.corners = project(cam, pose(0, 0, 250, 8, 0, 0), spec.object_points());
    EXPECT_TRUE(c.offer(tilted, tilted, &why)) << why;  // small shift but a new tilt
    BoardDetection moving = a;
    moving.corners = project(cam, pose(40, 0, 250, 0, 0, 0), spec.object_points());
    EXPECT_FALSE(c.offer(moving, a, &why));
    EXPECT_NE(why.find("moving"), std::string::npos);
    EXPECT_EQ(c.stats().views, 2);
    EXPECT_FALSE(c.stats().advice.empty());
}

TEST(Intrinsics, CollectorWaitsForADeterminedPrincipalPoint) {
    BoardSpec spec;
    const CameraModel truth = truth_camera();
    CollectOptions o;
    o.views_wanted = 6;
    o.min_coverage = 0.0;
    o.max_principal_sigma_px = 1.0;
    ViewCollector c(spec, truth.width, truth.height, truth, o);
    const auto poses = view_poses();
    for (const auto& T : poses) {
        BoardDetection d;
        d.found = true;
        d.corners = project(truth, T, spec.object_points());
        c.offer(d, d);
    }
    ASSERT_GE(c.views().size(), 6u);
    CameraModel m = truth;
    EXPECT_FALSE(c.complete());  // no fit yet: the standard deviations are unknown
    m.sigma_px = {1.0, 1.0, 1.8, 0.6};
    c.set_model(m);
    EXPECT_FALSE(c.complete());
    EXPECT_NE(c.stats().advice.find("principal point"), std::string::npos) << c.stats().advice;
    m.sigma_px = {1.0, 1.0, 0.7, 0.6};
    c.set_model(m);
    EXPECT_TRUE(c.complete()) << c.stats().advice;
    // The fit reports them: on exact corners of 16 tilted views they are small.
    std::vector<std::vector<Eigen::Vector2d>> views;
    for (const auto& T : poses) views.push_back(project(truth, T, spec.object_points()));
    IntrinsicsOptions io;
    auto r = calibrate_intrinsics(spec, views, truth.width, truth.height, io);
    ASSERT_TRUE(r) << r.message();
    EXPECT_GT(r->model.sigma_px[2], 0.0);
    EXPECT_LT(r->model.sigma_px[2], 0.1);
}

TEST(Registration, RecoversTheTransformBetweenCameras) {
    BoardSpec spec;
    const CameraModel a = truth_camera();
    CameraModel b = a;
    b.width = 1020;
    b.height = 767;
    b.fx = b.fy = 2931.9;
    b.cx = 509.5;
    b.cy = 383;
    b.distortion = {};
    Eigen::Isometry3d a_T_b = Eigen::Isometry3d::Identity();
    a_T_b.linear() = Eigen::AngleAxisd(0.235, Eigen::Vector3d::UnitY()).toRotationMatrix();
    a_T_b.translation() = Eigen::Vector3d(-46.7, 0.0, 62.1);
    std::vector<ViewPair> pairs;
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0, 0.05);
    for (const auto& p : view_poses()) {
        ViewPair vp;
        vp.a = project(a, p, spec.object_points());
        vp.b = project(b, a_T_b.inverse() * p, spec.object_points());
        for (auto& q : vp.a) q += Eigen::Vector2d(noise(rng), noise(rng));
        for (auto& q : vp.b) q += Eigen::Vector2d(noise(rng), noise(rng));
        pairs.push_back(vp);
    }
    auto r = register_cameras(spec, a, b, pairs);
    ASSERT_TRUE(r) << r.message();
    EXPECT_LT((r->a_T_b.translation() - a_T_b.translation()).norm(), 0.1);
    EXPECT_LT(Eigen::AngleAxisd(r->a_T_b.linear().transpose() * a_T_b.linear()).angle() * 180 / M_PI, 0.05);
    EXPECT_LT(r->reprojection_rms_px, 0.1);
    EXPECT_FALSE(register_cameras(spec, a, b, {pairs[0], pairs[1]}));
}

namespace {
// Thin lens of the bench preset: z = (alpha v + beta) / (gamma v + 1).
MetricModel bench_thin_lens() {
    MetricModel m;
    m.alpha = 2.3463;
    m.beta = 230.4857;
    m.gamma = 0.046926;
    return m;
}
}  // namespace

TEST(MetricModel, FitsTheThinLensFromNoisySamples) {
    const MetricModel truth = bench_thin_lens();
    MetricModel nominal = truth;
    nominal.alpha *= 1.02;  // a description a little off
    std::mt19937 rng(2);
    std::normal_distribution<double> noise(0, 0.05);
    std::uniform_real_distribution<double> zs(186, 214);
    std::vector<MetricSample> s;
    for (int k = 0; k < 40000; ++k) {
        const double z = zs(rng);
        s.push_back({truth.v(z) * (1 + noise(rng)), z});
    }
    for (int k = 0; k < 2000; ++k) s.push_back({2.2, zs(rng)});  // saturated estimates
    auto m = fit_metric_model(s, nominal);
    ASSERT_TRUE(m) << m.message();
    for (double z = 188; z <= 212; z += 2) EXPECT_NEAR(m->z(truth.v(z)), z, 0.2) << z;
    std::vector<MetricSample> narrow;
    for (int k = 0; k < 1000; ++k) narrow.push_back({truth.v(200 + k * 1e-3), 200 + k * 1e-3});
    EXPECT_FALSE(fit_metric_model(narrow, nominal));
    EXPECT_FALSE(fit_metric_model({}, nominal));
}

TEST(MetricModel, PairsEachBinWithTheDepthOfItsSamples) {
    // Board views at discrete depths, each 0.1 mm into its 1 mm bin: a bin's
    // samples are not at its centre (pairing them with it put the model 0.4 mm off).
    const MetricModel truth = bench_thin_lens();
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0, 0.02);
    std::vector<MetricSample> s;
    for (double z = 185.1; z < 215; z += 2.0) {
        for (int k = 0; k < 500; ++k) s.push_back({truth.v(z) * (1 + noise(rng)), z});
    }
    auto m = fit_metric_model(s, truth);
    ASSERT_TRUE(m) << m.message();
    for (double z = 186; z <= 214; z += 2) EXPECT_NEAR(m->z(truth.v(z)), z, 0.03) << z;
    EXPECT_DOUBLE_EQ(m->z_min_mm, 185.0);
    EXPECT_DOUBLE_EQ(m->z_max_mm, 214.0);
    // Samples beyond the model's range (where the matching saturates at its
    // search range's end) are not used when the range is given.
    for (int k = 0; k < 2000; ++k) s.push_back({8.0, 181.0 + 3.0 * k / 2000});
    MetricFitOptions o;
    o.z_min_mm = 185;
    o.z_max_mm = 215;
    auto r = fit_metric_model(s, truth, o);
    ASSERT_TRUE(r) << r.message();
    EXPECT_DOUBLE_EQ(r->z_min_mm, 185.0);
    for (double z = 186; z <= 214; z += 2) EXPECT_NEAR(r->z(truth.v(z)), z, 0.03) << z;
    o.z_min_mm = 300;
    o.z_max_mm = 400;
    const auto none = fit_metric_model(s, truth, o);
    ASSERT_FALSE(none);
    EXPECT_NE(none.message().find("within z 300.0..400.0 mm"), std::string::npos) << none.message();
}

TEST(MetricModel, SamplesABoardPlaneInADepthImage) {
    BoardSpec spec;
    const int w = 200, h = 150;
    std::vector<float> v(static_cast<size_t>(w) * h, 3.0f), conf(v.size(), 1.0f);
    DepthGrid g{w, h, 700, 700, 99.5, 74.5, v.data(), conf.data()};
    const Eigen::Isometry3d T = pose(0, 0, 200, 10, 0, 0);
    const auto s = board_depth_samples(g, T, spec, 1.0, 0.5);
    ASSERT_GT(s.size(), 1000u);
    for (size_t k = 0; k < s.size(); k += 97) {
        EXPECT_GT(s[k].z_mm, 190);
        EXPECT_LT(s[k].z_mm, 210);
    }
}

TEST(RobotRegistration, UmeyamaAndReprojectionRefinement) {
    const CameraModel cam = truth_camera();
    Eigen::Isometry3d base_T_cam = Eigen::Isometry3d::Identity();
    base_T_cam.linear() =
        Eigen::AngleAxisd(2.9, Eigen::Vector3d(0.1, 1, 0.2).normalized()).toRotationMatrix();
    base_T_cam.translation() = Eigen::Vector3d(500, -60, 450);
    std::vector<PointPair> pairs;
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-25, 25);
    for (int k = 0; k < 200; ++k) {
        PointPair p;
        p.camera_mm = Eigen::Vector3d(u(rng), u(rng) * 0.6, 257 + u(rng) * 0.6);
        p.base_mm = base_T_cam * p.camera_mm;
        p.pixel = project(cam, Eigen::Isometry3d::Identity(), {p.camera_mm})[0];
        p.has_pixel = true;
        p.camera_mm.z() += 1.5;  // a depth bias the 2D refinement removes
        pairs.push_back(p);
    }
    auto plain = register_robot(pairs, nullptr);
    ASSERT_TRUE(plain) << plain.message();
    EXPECT_GT((plain->base_T_camera.translation() - base_T_cam.translation()).norm(), 1.0);
    auto refined = register_robot(pairs, &cam);
    ASSERT_TRUE(refined) << refined.message();
    EXPECT_TRUE(refined->refined);
    EXPECT_LT((refined->base_T_camera.translation() - base_T_cam.translation()).norm(), 0.05);
    EXPECT_LT(refined->reprojection_rms_px, 0.01);
    std::vector<PointPair> line;
    for (int k = 0; k < 50; ++k)
        line.push_back({Eigen::Vector3d(k, 0, 250), Eigen::Vector3d(k, 0, 250), {0, 0}, false});
    auto bad = register_robot(line, nullptr);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.message().find("collinear"), std::string::npos);
    EXPECT_FALSE(register_robot({}, nullptr));
}

TEST(Store, VersionsAreKeptAndSwitchedAtomically) {
    const std::string dir = testing::TempDir() + "/nirtrack_store_test";
    std::filesystem::remove_all(dir);
    CalibrationStore store(dir);
    EXPECT_TRUE(store.current_version().empty());
    nirtrack::msg::CameraCalibration c;
    c.camera("nir");
    c.width_px(2048);
    c.height_px(1088);
    c.fx_px(2900);
    c.fy_px(2900);
    c.cx_px(1024);
    c.cy_px(544);
    c.distortion_model("plumb_bob");
    for (int k = 0; k < 5; ++k) c.distortion().push_back(0);
    auto s1 = store.begin();
    ASSERT_TRUE(s1);
    ASSERT_TRUE(nirtrack::calibration::write_camera_calibration(*s1 + "/nir.yaml", c));
    auto v1 = store.commit(*s1, "board", {{"nir.reprojection_rms_px", "0.12"}});
    ASSERT_TRUE(v1) << v1.message();
    EXPECT_EQ(store.current_version(), *v1);
    // A second version carries the first one's files.
    auto s2 = store.begin();
    ASSERT_TRUE(s2);
    EXPECT_TRUE(std::filesystem::exists(*s2 + "/nir.yaml"));
    auto v2 = store.commit(*s2, "robot", {});
    ASSERT_TRUE(v2);
    EXPECT_NE(*v1, *v2);
    auto loaded = CalibrationStore::load(store.current_path());
    ASSERT_EQ(loaded.cameras.size(), 1u);
    EXPECT_TRUE(loaded.errors.empty());
    EXPECT_EQ(store.list().size(), 2u);
    EXPECT_EQ(store.list()[0].quality.at("nir.reprojection_rms_px"), "0.12");
    ASSERT_TRUE(store.use(*v1));
    EXPECT_EQ(store.current_version(), *v1);
    EXPECT_FALSE(store.use("no-such-version"));
    EXPECT_FALSE(store.use("../escape"));
    // An abandoned staging folder changes nothing.
    auto s3 = store.begin();
    ASSERT_TRUE(s3);
    store.abandon(*s3);
    EXPECT_EQ(store.current_version(), *v1);
    // A corrupt file in a version is reported, not loaded.
    {
        std::ofstream f(dir + "/versions/" + *v1 + "/bad_T_x.yaml");
        f << "%YAML:1.0\n---\nname: bad\n";
    }
    loaded = CalibrationStore::load(store.current_path());
    EXPECT_EQ(loaded.errors.size(), 1u);
    EXPECT_EQ(loaded.cameras.size(), 1u);
    std::filesystem::remove_all(dir);
}

TEST(CameraInfo, RoundTripAndReadAsCalibrationFile) {
    nirtrack::msg::CameraCalibration c;
    c.camera("nir");
    c.width_px(2048);
    c.height_px(1088);
    c.fx_px(2908.2);
    c.fy_px(2908.1);
    c.cx_px(1026.9);
    c.cy_px(540.6);
    c.distortion_model("plumb_bob");
    for (double d : {-0.08, 0.013, 0.0004, -0.0003, 0.0}) c.distortion().push_back(d);
    const std::string path = testing::TempDir() + "/nir.camera_info.yaml";
    ASSERT_TRUE(nirtrack::calibration::write_camera_info(path, c));
    auto r = nirtrack::calibration::read_calibration_file(path);
    ASSERT_TRUE(r) << r.message();
    ASSERT_TRUE(r->is_camera);
    EXPECT_NEAR(r->camera.fx_px(), 2908.2, 1e-9);
    EXPECT_NEAR(r->camera.cy_px(), 540.6, 1e-9);
    ASSERT_EQ(r->camera.distortion().size(), 5u);
    EXPECT_NEAR(r->camera.distortion()[1], 0.013, 1e-12);
    {
        std::ofstream f(path);
        f << "image_width: 10\nimage_height: 10\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0, 50, 0, 1, 5, "
             "0, 0, 1]}\n";
    }
    auto bad = nirtrack::calibration::read_calibration_file(path);
    EXPECT_FALSE(bad);  // principal point outside the image
}

TEST(RobotRegistration, FixtureSamplesWithASymmetricLayout) {
    // A square fixture: the tracker may name its axes turned by 90 degrees;
    // the registration pairs markers through the robot, not the tracker's axes.
    const CameraModel cam = truth_camera();
    Eigen::Isometry3d base_T_cam = Eigen::Isometry3d::Identity();
    base_T_cam.linear() =
        Eigen::AngleAxisd(3.0, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    base_T_cam.translation() = Eigen::Vector3d(500, -60, 450);
    const std::vector<Eigen::Vector3d> layout = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    std::vector<FixtureSample> samples;
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> u(-20, 20);
    std::normal_distribution<double> noise(0, 0.3);
    for (int k = 0; k < 100; ++k) {
        FixtureSample s;
        s.base_T_tool = Eigen::Isometry3d::Identity();
        s.base_T_tool.translation() = base_T_cam * Eigen::Vector3d(u(rng), u(rng), 257 + 0.5 * u(rng));
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (size_t m = 0; m < layout.size(); ++m) {
            Eigen::Vector3d p =
                base_T_cam.inverse() * (s.base_T_tool * layout[(m + 1) % 4]);  // shuffled order
            s.markers_pixel.push_back(project(cam, Eigen::Isometry3d::Identity(), {p})[0]);
            p += Eigen::Vector3d(noise(rng), noise(rng), 1.0 + noise(rng));  // depth noise and bias
            s.markers_camera_mm.push_back(p);
            sum += p;
        }
        s.centroid_camera_mm = sum / 4.0;
        samples.push_back(s);
    }
    auto r = register_robot_fixture(samples, layout, &cam);
    ASSERT_TRUE(r) << r.message();
    EXPECT_EQ(r->pairs, 400);
    EXPECT_LT((r->base_T_camera.translation() - base_T_cam.translation()).norm(), 0.1);
    EXPECT_LT(
        Eigen::AngleAxisd(r->base_T_camera.linear().transpose() * base_T_cam.linear()).angle() * 180 / M_PI,
        0.02);
    EXPECT_FALSE(register_robot_fixture(samples, {}, &cam));
    EXPECT_FALSE(register_robot_fixture({}, layout, &cam));
}

TEST(Board, SaddlePointRefinementOnExactRenders) {
    BoardSpec spec;
    CameraModel cam = truth_camera();
    cam.distortion = {};
    // Not axis-aligned: edges along the pixel grid are quantised to the
    // render's 1/8 px samples.
    for (const auto& T : {pose(0, 0, 257, 0, 0, 7), pose(20, 10, 257, 25, -10, 20)}) {
        const auto img = render(spec, cam, T, 8, 300, 1750, 150, 950);
        const GrayView view{img.data(), cam.width, cam.height, cam.width};
        const auto truth = project(cam, T, spec.object_points());
        auto rms = [&](const BoardDetection& d) {
            double ss = 0;
            for (size_t k = 0; k < truth.size(); ++k) ss += (truth[k] - d.corners[k]).squaredNorm();
            return std::sqrt(ss / static_cast<double>(truth.size()));
        };
        DetectOptions subpix_only;
        subpix_only.saddle_sigma_px = 0;
        const BoardDetection plain = detect_board(view, spec, subpix_only), saddle = detect_board(view, spec);
        ASSERT_TRUE(plain.found && saddle.found);
        // cornerSubPix alone was 0.07 px off here, which left the principal
        // point determined to only 1.2-1.5 px on the bench.
        EXPECT_LT(rms(saddle), 0.02);
        EXPECT_LT(rms(saddle), 0.5 * rms(plain));
    }
}
