// The board and robot workflows in process: rendered frames go into the
// collection as the service's readers would give them, and the solver's
// result is checked against the cameras that rendered them.
#include "nirtrack/calibrate/board_workflow.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "board_images.h"
#include "nirtrack/calibrate/messages.h"
#include "nirtrack/calibrate/offline.h"
#include "nirtrack/calibrate/robot_workflow.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/geometry/msg_conversions.h"

using namespace nirtrack;
using namespace nirtrack::calibrate;
using namespace nirtrack::calibrate::test;

namespace {

CameraModel small_camera(int width, int height, double f) {
    CameraModel m;
    m.width = width;
    m.height = height;
    m.fx = m.fy = f;
    m.cx = 0.5 * width - 0.5 + 3.2;
    m.cy = 0.5 * height - 0.5 - 2.1;
    return m;
}

// Board poses that keep the whole board in both small cameras.
std::vector<Eigen::Isometry3d> near_poses(int n) {
    std::vector<Eigen::Isometry3d> p;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < n; ++k)
        p.push_back(pose(8 * u(rng), 6 * u(rng), 265 + 15 * u(rng), 22 * u(rng), 22 * u(rng), 30 * u(rng)));
    return p;
}

msg::Image image(const std::vector<uint8_t>& pixels, const CameraModel& m, int64_t stamp_ns,
                 double exposure_us) {
    msg::Image im;
    im.header().stamp_ns(stamp_ns);
    im.width_px(static_cast<uint32_t>(m.width));
    im.height_px(static_cast<uint32_t>(m.height));
    im.step_bytes(static_cast<uint32_t>(m.width));
    im.encoding("mono8");
    im.exposure_us(exposure_us);
    im.data(pixels);
    return im;
}

struct Recorder : BoardListener {
    int rejected = 0;
    std::map<std::string, uint64_t> counts;
    std::vector<msg::CalibrationProgress> progress_messages;
    void progress(const msg::CalibrationProgress& p) override { progress_messages.push_back(p); }
    void frame_rejected() override { ++rejected; }
    void views(const std::string& key, uint64_t n) override { counts[key] = n; }
};

void drain(BoardCollection& c) {
    while (c.step()) {
    }
}

// The NIR and plenoptic cameras of the pairing tests and where the second is.
struct Rig {
    CameraModel nir = small_camera(960, 720, 2400);
    CameraModel plen = small_camera(960, 720, 2000);
    Eigen::Isometry3d nir_T_plen = [] {
        Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
        t.linear() = Eigen::AngleAxisd(0.08, Eigen::Vector3d::UnitY()).toRotationMatrix();
        t.translation() = Eigen::Vector3d(-20, 1.5, 5);
        return t;
    }();
    LoadedCalibration current() const {
        LoadedCalibration cal;
        cal.cameras = {to_message("nir", nir, "v0"), to_message("plenoptic", plen, "v0")};
        return cal;
    }
};

// Feeds each pose twice (the second frame shows the board still), the NIR
// frame of each exposure `nir_offset_ms` from the plenoptic one.
void feed_pairs(BoardCollection& c, const Rig& rig, const std::vector<Eigen::Isometry3d>& poses,
                double nir_offset_ms) {
    const BoardSpec spec;
    int64_t t = 1'000'000'000;
    for (const auto& p : poses) {
        const auto nir = render(spec, rig.nir, p, 2);
        const auto plen = render(spec, rig.plen, rig.nir_T_plen.inverse() * p, 2);
        for (int rep = 0; rep < 2; ++rep) {
            c.add_nir(image(nir, rig.nir, t + static_cast<int64_t>(nir_offset_ms * 1e6), 50000));
            c.add_plenoptic(image(plen, rig.plen, t, 20000));
            drain(c);
            t += 200'000'000;
        }
    }
}

}  // namespace

TEST(BoardWorkflow, NirIntrinsicsFromStillViews) {
    CalibrateOptions o;
    o.cameras = {"nir"};
    o.steps = {"intrinsics"};
    o.views = 6;
    o.min_coverage = 0;
    o.max_principal_sigma_px = 0;
    const CameraModel truth = small_camera(960, 720, 2400);
    Recorder rec;
    BoardCollection c(o, LoadedCalibration{}, rec);
    ASSERT_TRUE(c.check());
    const BoardSpec spec;
    int64_t t = 1'000'000'000;
    for (const auto& p : near_poses(8)) {
        const auto pixels = render(spec, truth, p, 2);
        for (int rep = 0; rep < 2; ++rep) {  // the first frame of a pose is not known to be still
            c.add_nir(image(pixels, truth, t, 50000));
            drain(c);
            t += 50'000'000;
        }
        if (c.done()) break;
    }
    ASSERT_TRUE(c.done()) << c.nir().collector->views().size() << " views";
    EXPECT_EQ(rec.counts["views.nir"], 6u);
    EXPECT_FALSE(rec.progress_messages.empty());
    EXPECT_EQ(rec.progress_messages.back().camera(), "nir");
    // A malformed frame is counted and changes nothing.
    msg::Image bad = image(std::vector<uint8_t>(10, 0), truth, t, 50000);
    c.add_nir(bad);
    drain(c);
    EXPECT_EQ(rec.rejected, 1);

    const BoardSolution s = solve_board(c);
    ASSERT_TRUE(s.calibration) << s.failed_step << ": " << s.why;
    ASSERT_TRUE(s.calibration->nir_file);
    const CameraModel& m = *s.calibration->nir_file;
    EXPECT_NEAR(m.fx / truth.fx, 1.0, 0.01);
    EXPECT_NEAR(m.cx, truth.cx, 5.0);
    EXPECT_NEAR(m.cy, truth.cy, 5.0);
    EXPECT_LT(m.rms_px, 0.3);
    EXPECT_EQ(s.calibration->quality.at("nir.views"), "6");
    EXPECT_FALSE(s.calibration->nir_T_plenoptic);

    const std::string dir = ::testing::TempDir() + "/board_workflow_nir";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    ASSERT_TRUE(write_board_calibration(*s.calibration, dir));
    auto file = calibration::read_calibration_file(dir + "/nir.yaml");
    ASSERT_TRUE(file) << file.message();
    EXPECT_TRUE(file->is_camera);
    EXPECT_NEAR(file->camera.fx_px(), m.fx, 1e-6);
    EXPECT_TRUE(std::filesystem::exists(dir + "/nir.camera_info.yaml"));
}

TEST(BoardWorkflow, PairsOnlyFramesOfTheSameExposure) {
    const Rig rig;
    CalibrateOptions o;
    o.steps = {"registration"};  // intrinsics from the current calibration
    o.pairs = 5;
    o.min_coverage = 0;
    o.plenoptic_min_coverage = 0;
    o.max_principal_sigma_px = 0;
    const auto poses = near_poses(6);
    {
        Recorder rec;
        BoardCollection c(o, rig.current(), rec);
        ASSERT_TRUE(c.check());
        feed_pairs(c, rig, poses, 10.0);  // exposures of 50 and 20 ms, middles 10 ms apart: they overlap
        EXPECT_GE(c.pairs().size(), 5u);
        EXPECT_EQ(rec.counts["views.pairs"], c.pairs().size());
        const BoardSolution s = solve_board(c);
        ASSERT_TRUE(s.calibration) << s.failed_step << ": " << s.why;
        ASSERT_TRUE(s.calibration->nir_T_plenoptic);
        const auto& t = s.calibration->nir_T_plenoptic->transform().translation_mm();
        EXPECT_NEAR(t.x(), rig.nir_T_plen.translation().x(), 0.5);
        EXPECT_NEAR(t.y(), rig.nir_T_plen.translation().y(), 0.5);
        EXPECT_NEAR(t.z(), rig.nir_T_plen.translation().z(), 2.0);
        EXPECT_FALSE(s.calibration->nir_file);  // no intrinsics step: nothing new for the cameras
    }
    {
        // NIR frames 40 ms from the plenoptic ones: the exposures (25 + 10 ms
        // either side of the middles) do not overlap, so no frame is paired.
        Recorder rec;
        BoardCollection c(o, rig.current(), rec);
        feed_pairs(c, rig, poses, 40.0);
        EXPECT_EQ(c.pairs().size(), 0u);
        EXPECT_FALSE(c.done());
        const BoardSolution s = solve_board(c);
        EXPECT_FALSE(s.calibration);
        EXPECT_EQ(s.failed_step, "registration");
    }
}

TEST(BoardWorkflow, NeedsCurrentIntrinsicsWithoutTheIntrinsicsStep) {
    CalibrateOptions o;
    o.steps = {"registration"};
    Recorder rec;
    BoardCollection c(o, LoadedCalibration{}, rec);
    const Status st = c.check();
    ASSERT_FALSE(st);
    EXPECT_NE(st.message().find("no intrinsics of 'nir'"), std::string::npos) << st.message();
    // Nothing arrived: the solver names the camera whose frames are missing.
    CalibrateOptions intr;
    BoardCollection empty(intr, LoadedCalibration{}, rec);
    const BoardSolution s = solve_board(empty);
    EXPECT_EQ(s.failed_step, "nir intrinsics");
    EXPECT_NE(s.why.find("no nir frames"), std::string::npos);
}

TEST(RobotWorkflow, SamplesNeedTheRobotPoseAtTheExposureAndRefusePredictions) {
    const std::string fixture = ::testing::TempDir() + "/robot_fixture.yaml";
    {
        std::ofstream f(fixture);
        f << "tools:\n  - name: fixture\n    markers:\n      - {id: 0, position_mm: [-4, -4, 0]}\n      - "
             "{id: 1, position_mm: [4, -4, 0]}\n"
             "      - {id: 2, position_mm: [-4, 4, 0]}\n      - {id: 3, position_mm: [5, 5, 0]}\n";
    }
    CalibrateOptions o;
    o.fixture_file = fixture;
    o.robot_samples = 3;
    o.robot_min_step_mm = 2.0;
    auto tool = load_robot_tool(o);
    ASSERT_TRUE(tool) << tool.message();
    RobotCollection c(o, *tool);
    Eigen::Isometry3d base_T_nir = Eigen::Isometry3d::Identity();
    base_T_nir.translation() = Eigen::Vector3d(100, -50, 20);
    auto add_frame = [&](int64_t stamp, const Eigen::Vector3d& at, bool predicted) {
        Eigen::Isometry3d nir_T_tool = Eigen::Isometry3d::Identity();
        nir_T_tool.translation() = at;
        msg::MarkerArray ma;
        ma.header().stamp_ns(stamp);
        if (predicted) ma.predicted_stamp_ns(stamp + 40'000'000);
        for (size_t k = 0; k < tool->layout_mm.size(); ++k) {
            msg::Marker mk;
            mk.id(static_cast<uint32_t>(k));
            mk.state(msg::MARKER_TRACKING);
            mk.depth_source(msg::DEPTH_FULL_3D);
            const Eigen::Vector3d p = nir_T_tool * tool->layout_mm[k];
            mk.position_nir_mm().x(p.x());
            mk.position_nir_mm().y(p.y());
            mk.position_nir_mm().z(p.z());
            ma.markers().push_back(mk);
        }
        const bool kept = c.add_markers(ma);
        msg::ToolPoseArray tp;
        tp.header().stamp_ns(stamp);
        msg::ToolPose pose;
        pose.tool("fixture");
        pose.valid(true);
        pose.markers_used(4);
        pose.markers_expected(4);
        pose.pose(geometry::to_msg(nir_T_tool, "nir", "fixture"));
        tp.tools().push_back(pose);
        c.add_tools(tp);
        return kept;
    };
    auto add_robot = [&](int64_t stamp, const Eigen::Vector3d& nir_at) {
        msg::RobotPose rp;
        rp.header().stamp_ns(stamp);
        Eigen::Isometry3d nir_T_tool = Eigen::Isometry3d::Identity();
        nir_T_tool.translation() = nir_at;
        rp.base_T_tool(geometry::to_msg(base_T_nir * nir_T_tool, "world", "tool"));
        c.add_robot(rp);
    };
    // Robot poses 20 ms apart around the exposures of the first two frames only.
    add_robot(980'000'000, {0, 0, 200});
    add_robot(1'000'000'000, {0, 0, 200});
    add_robot(1'020'000'000, {0, 0, 200});
    EXPECT_TRUE(add_frame(1'000'000'000, {0, 0, 200}, false));
    EXPECT_TRUE(
        add_frame(1'010'000'000, {0.5, 0, 200}, false));  // moved less than robot.min_step_mm: no sample
    c.step();
    EXPECT_EQ(c.samples().size(), 1u);
    EXPECT_FALSE(add_frame(1'015'000'000, {10, 0, 200}, true));  // predicted: refused
    c.step();
    EXPECT_EQ(c.samples().size(), 1u);
    add_robot(1'040'000'000, {10, 10, 210});
    add_robot(1'060'000'000, {10, 10, 210});
    EXPECT_TRUE(add_frame(1'050'000'000, {10, 10, 210}, false));
    EXPECT_TRUE(add_frame(2'000'000'000, {30, 10, 210}, false));  // no robot pose near it yet: waits
    c.step();
    EXPECT_EQ(c.samples().size(), 2u);
    const FixtureSample& s = c.samples().back();
    EXPECT_LT((s.base_T_tool.translation() - (base_T_nir * Eigen::Vector3d(10, 10, 210))).norm(), 1e-6);
    EXPECT_EQ(s.markers_camera_mm.size(), 4u);
    EXPECT_FALSE(c.done());
    // Too few samples to solve: the registration says so.
    auto r = solve_robot(c, std::nullopt);
    EXPECT_FALSE(r);
    o.robot_tool = "other";
    EXPECT_FALSE(load_robot_tool(o));
}

TEST(CalibrateOffline, ListUseAndCheckAVersion) {
    const std::string dir = ::testing::TempDir() + "/offline_calibration";
    std::filesystem::remove_all(dir);
    CalibrationStore store(dir);
    auto staging = store.begin();
    ASSERT_TRUE(staging) << staging.message();
    ASSERT_TRUE(calibration::write_camera_calibration(*staging + "/nir.yaml",
                                                      to_message("nir", small_camera(960, 720, 2400), "")));
    auto version = store.commit(*staging, "board: intrinsics", {{"nir.reprojection_rms_px", "0.1"}});
    ASSERT_TRUE(version) << version.message();
    std::ostringstream out, err;
    EXPECT_EQ(offline_command("list", {"--dir", dir}, out, err), 0);
    EXPECT_NE(out.str().find("* " + *version), std::string::npos) << out.str();
    EXPECT_NE(out.str().find("nir.reprojection_rms_px: 0.1"), std::string::npos);
    EXPECT_EQ(offline_command("use", {"--dir", dir}, out, err), 2);  // no version given
    EXPECT_EQ(offline_command("use", {"no-such-version", "--dir", dir}, out, err), 1);
    EXPECT_EQ(offline_command("check", {dir + "/current/nir.yaml"}, out, err), 0);
    EXPECT_NE(out.str().find("ok, camera 'nir' 960x720"), std::string::npos) << out.str();
    EXPECT_EQ(offline_command("check", {dir + "/current/missing.yaml"}, out, err), 1);
}

TEST(CalibrateServe, EachVersionIsPublishedOnce) {
    const std::string dir = ::testing::TempDir() + "/serve_calibration";
    std::filesystem::remove_all(dir);
    CalibrationStore store(dir);
    CurrentVersionFollower follower(store);
    EXPECT_FALSE(follower.poll());
    EXPECT_TRUE(follower.none_yet());
    auto commit = [&] {
        auto staging = store.begin();
        EXPECT_TRUE(staging);
        EXPECT_TRUE(calibration::write_camera_calibration(
            *staging + "/nir.yaml", to_message("nir", small_camera(960, 720, 2400), "")));
        return *store.commit(*staging, "board: intrinsics", {});
    };
    const std::string v1 = commit();
    auto cal = follower.poll();
    ASSERT_TRUE(cal);
    EXPECT_FALSE(follower.none_yet());
    EXPECT_EQ(cal->version, v1);
    EXPECT_EQ(cal->cameras.size(), 1u);
    EXPECT_TRUE(cal->errors.empty());
    EXPECT_FALSE(follower.poll());  // unchanged
    const std::string v2 = commit();
    ASSERT_NE(v1, v2);
    cal = follower.poll();
    ASSERT_TRUE(cal);
    EXPECT_EQ(cal->version, v2);
    ASSERT_TRUE(store.use(v1));  // a roll back is a change too
    cal = follower.poll();
    ASSERT_TRUE(cal);
    EXPECT_EQ(cal->version, v1);
}
