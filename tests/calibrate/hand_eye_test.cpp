// The robot workflow's hand-eye solve against a known offset of the fixture
// on the flange: synthetic poses with the noise of the realistic bench.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nirtrack/calibrate/extrinsics.h"

namespace nirtrack::calibrate {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Eigen::Isometry3d pose(double x, double y, double z, double rx, double ry, double rz) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(x, y, z);
    t.linear() = (Eigen::AngleAxisd(rz * kDeg, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(ry * kDeg, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(rx * kDeg, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    return t;
}

double angle_deg(const Eigen::Matrix3d& R) {
    return Eigen::AngleAxisd(R).angle() / kDeg;
}

struct Bench {
    Eigen::Isometry3d base_T_camera = pose(500, -60, 450, 180, 13.5, 90);
    Eigen::Isometry3d flange_T_fixture = pose(10, -6, 42, 4, -3, 15);
    std::vector<Eigen::Vector3d> layout{{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    double marker_noise_mm = 0.1, robot_noise_mm = 0.05, pose_noise_deg = 2.0, pose_noise_mm = 0.5;
    double tilt_deg = 20, yaw_deg = 25;  // the fixture's rotation range (0: it only translates)

    std::vector<FixtureSample> samples(int n, uint64_t seed) const {
        std::mt19937_64 rng(seed);
        std::uniform_real_distribution<double> u(-1, 1);
        std::normal_distribution<double> g(0, 1);
        const auto jitter = [&](double mm) -> Eigen::Vector3d {  // a value, not an expression of a temporary
            return Eigen::Vector3d(g(rng), g(rng), g(rng)) * mm;
        };
        std::vector<FixtureSample> out;
        for (int i = 0; i < n; ++i) {
            const Eigen::Isometry3d world_T_fixture =
                pose(500 + 25 * u(rng), 25 * u(rng), 200 + 15 * u(rng), tilt_deg * u(rng), tilt_deg * u(rng),
                     yaw_deg * u(rng));
            FixtureSample s;
            s.base_T_tool = world_T_fixture * flange_T_fixture.inverse();
            s.base_T_tool.translation() += jitter(robot_noise_mm);
            const Eigen::Isometry3d camera_T_fixture = base_T_camera.inverse() * world_T_fixture;
            s.camera_T_fixture = camera_T_fixture;
            s.camera_T_fixture.linear() =
                (Eigen::AngleAxisd(pose_noise_deg * kDeg * g(rng), jitter(1.0).normalized()) *
                 camera_T_fixture.linear())
                    .eval();
            s.camera_T_fixture.translation() += jitter(pose_noise_mm);
            s.has_pose = true;
            for (size_t k = layout.size(); k-- > 0;)  // the tracker's own order
                s.markers_camera_mm.push_back(camera_T_fixture * layout[k] + jitter(marker_noise_mm));
            s.centroid_camera_mm = camera_T_fixture * Eigen::Vector3d::Zero();
            out.push_back(s);
        }
        return out;
    }
};

// A known offset recovered: 60 poses turning by +-20 deg and +-25 deg, markers 0.1 mm rms, the robot
// 0.05 mm, the tracker's fixture poses 2 deg and 0.5 mm off: the markers on the flange within 0.15 mm,
// base_T_camera within 0.4 mm (0.27 measured: its rotation's error times the 257 mm to the camera)
// and 0.05 deg.
TEST(HandEye, AKnownOffsetOfTheFixtureOnTheFlangeIsRecovered) {
    const Bench b;
    auto r = register_robot_hand_eye(b.samples(60, 1), b.layout);
    ASSERT_TRUE(r) << r.message();
    ASSERT_TRUE(r->offset_estimated) << r->summary;
    EXPECT_GT(r->rotation_span_deg, 30.0);
    // The layout is symmetric by quarter turns about its normal: compare what it decides, the
    // markers' positions on the flange.
    double worst = 0;
    for (const auto& m : b.layout) {
        double nearest = 1e9;
        for (const auto& n : b.layout)
            nearest = std::min(nearest, (r->flange_T_fixture * m - b.flange_T_fixture * n).norm());
        worst = std::max(worst, nearest);
    }
    EXPECT_LT(worst, 0.15);
    EXPECT_LT((r->base_T_camera.translation() - b.base_T_camera.translation()).norm(), 0.4);
    EXPECT_LT(angle_deg(r->base_T_camera.linear().transpose() * b.base_T_camera.linear()), 0.05);
    EXPECT_LT(r->residual_rms_mm, 0.2);
    EXPECT_EQ(r->poses, 60);
}

// More poses, a better offset (printed: docs/calibration.md quotes it).
TEST(HandEye, TheOffsetImprovesWithThePoses) {
    const Bench b;
    std::vector<double> worst_of;
    for (int n : {10, 20, 40, 80}) {
        double worst = 0, camera = 0;
        for (uint64_t seed = 1; seed <= 5; ++seed) {
            auto r = register_robot_hand_eye(b.samples(n, seed), b.layout, 10.0, 2.0, 4 * n / 2);
            ASSERT_TRUE(r) << n << ": " << r.message();
            ASSERT_TRUE(r->offset_estimated);
            for (const auto& m : b.layout) {
                double nearest = 1e9;
                for (const auto& k : b.layout)
                    nearest = std::min(nearest, (r->flange_T_fixture * m - b.flange_T_fixture * k).norm());
                worst = std::max(worst, nearest);
            }
            camera =
                std::max(camera, (r->base_T_camera.translation() - b.base_T_camera.translation()).norm());
        }
        std::printf(
            "hand-eye, %d poses (5 seeds): markers on the flange within %.3f mm, base_T_camera %.3f mm\n", n,
            worst, camera);
        worst_of.push_back(worst);
    }
    EXPECT_LT(worst_of.back(), worst_of.front());
    EXPECT_LT(worst_of.back(), 0.15);
}

// A fixture that only translates leaves the offset unobservable: it stays the identity, said so,
// and base_T_camera is the fixture registration's (right when there is no offset).
TEST(HandEye, WithoutRotationTheOffsetIsNotEstimated) {
    Bench b;
    b.tilt_deg = b.yaw_deg = 0;
    b.flange_T_fixture = Eigen::Isometry3d::Identity();
    auto r = register_robot_hand_eye(b.samples(40, 3), b.layout);
    ASSERT_TRUE(r) << r.message();
    EXPECT_FALSE(r->offset_estimated);
    EXPECT_TRUE(r->flange_T_fixture.isApprox(Eigen::Isometry3d::Identity()));
    EXPECT_NE(r->summary.find("turn the fixture about two axes"), std::string::npos) << r->summary;
    EXPECT_LT((r->base_T_camera.translation() - b.base_T_camera.translation()).norm(), 0.2);
}

TEST(HandEye, BadInputIsRefused) {
    const Bench b;
    auto samples = b.samples(20, 4);
    samples[3].base_T_tool.translation().x() = std::nan("");
    auto r = register_robot_hand_eye(samples, b.layout);
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("non-finite"), std::string::npos) << r.message();
    EXPECT_FALSE(register_robot_hand_eye(b.samples(20, 4), {}));
}

}  // namespace
}  // namespace nirtrack::calibrate
