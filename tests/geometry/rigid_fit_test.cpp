// The one rigid fit: known poses, weights, reflections and the cases it refuses.
#include "nirtrack/geometry/rigid_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

using namespace nirtrack::geometry;

namespace {
Eigen::Isometry3d some_pose() {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(-1, 2, 0.5).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(-30, 12, 205);
    return pose;
}
const std::vector<Eigen::Vector3d> kLayout{{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 1}, {0, 0, 3}};
}  // namespace

TEST(RigidFit, RecoversAKnownPoseAndItsResidual) {
    const Eigen::Isometry3d pose = some_pose();
    std::vector<Eigen::Vector3d> measured;
    for (const auto& m : kLayout) measured.push_back(pose * m);
    RigidFit f = fit_rigid(kLayout, measured);
    ASSERT_TRUE(f.valid) << f.why_invalid;
    EXPECT_EQ(f.points, 5);
    EXPECT_LT(f.rms_mm, 1e-9);
    EXPECT_TRUE(f.pose.isApprox(pose, 1e-9));
    // Noise of 0.1 mm per axis: the residual RMS is of that order (5 points, 6 dof).
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 0.1);
    for (auto& p : measured) p += Eigen::Vector3d(n(rng), n(rng), n(rng));
    f = fit_rigid(kLayout, measured);
    ASSERT_TRUE(f.valid);
    EXPECT_GT(f.rms_mm, 0.02);
    EXPECT_LT(f.rms_mm, 0.3);
    EXPECT_LT((f.pose.translation() - pose.translation()).norm(), 0.5);
}

TEST(RigidFit, WeightsActOnEachPairsResidual) {
    const Eigen::Isometry3d pose = some_pose();
    std::vector<Eigen::Vector3d> measured;
    for (const auto& m : kLayout) measured.push_back(pose * m);
    measured[4] += Eigen::Vector3d(0, 0, 20);  // an outlier
    const RigidFit plain = fit_rigid(kLayout, measured);
    ASSERT_TRUE(plain.valid);
    EXPECT_FALSE(plain.pose.isApprox(pose, 1e-3));
    // Weight 0 removes it: the pose of the other four is exact.
    const RigidFit without = fit_rigid(kLayout, measured, {1, 1, 1, 1, 0});
    ASSERT_TRUE(without.valid) << without.why_invalid;
    EXPECT_TRUE(without.pose.isApprox(pose, 1e-9));
    EXPECT_LT(without.rms_mm, 1e-9);
    // Weight 2 is the same as the pair given twice.
    std::vector<Eigen::Vector3d> model2 = kLayout, measured2 = measured;
    model2.push_back(kLayout[4]);
    measured2.push_back(measured[4]);
    const RigidFit twice = fit_rigid(model2, measured2);
    const RigidFit weighted = fit_rigid(kLayout, measured, {1, 1, 1, 1, 2});
    ASSERT_TRUE(twice.valid && weighted.valid);
    EXPECT_TRUE(weighted.pose.isApprox(twice.pose, 1e-9));
    EXPECT_NEAR(weighted.rms_mm, twice.rms_mm, 1e-9);
}

TEST(RigidFit, NeverReturnsAReflection) {
    // Measured points that are the mirror image of the model: the best proper rotation.
    std::vector<Eigen::Vector3d> mirrored;
    for (const auto& m : kLayout) mirrored.push_back(Eigen::Vector3d(m.x(), m.y(), -m.z()));
    const RigidFit f = fit_rigid(kLayout, mirrored);
    ASSERT_TRUE(f.valid);
    EXPECT_NEAR(f.pose.linear().determinant(), 1.0, 1e-12);
    EXPECT_GT(f.rms_mm, 0.1);
}

TEST(RigidFit, RefusesWhatHasNoUniquePose) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    RigidFit f = fit_rigid(line, line);
    EXPECT_FALSE(f.valid);
    EXPECT_EQ(f.why_invalid, "markers are collinear");
    f = fit_rigid({kLayout[0], kLayout[1]}, {kLayout[0], kLayout[1]});
    EXPECT_FALSE(f.valid);
    EXPECT_EQ(f.why_invalid, "fewer than 3 markers");
    EXPECT_FALSE(fit_rigid(kLayout, kLayout, {1, 1, 0, 0, 0}).valid);  // 2 with weight
    EXPECT_FALSE(fit_rigid(kLayout, kLayout, {1, 1, 1, -1, 1}).valid);
    EXPECT_FALSE(fit_rigid(kLayout, kLayout, {1, 1, 1, nan, 1}).valid);
    EXPECT_FALSE(fit_rigid(kLayout, kLayout, {1, 1}).valid);
    std::vector<Eigen::Vector3d> short_list(kLayout.begin(), kLayout.end() - 1);
    f = fit_rigid(kLayout, short_list);
    EXPECT_FALSE(f.valid);
    EXPECT_NE(f.why_invalid.find("size"), std::string::npos);
    std::vector<Eigen::Vector3d> bad = kLayout;
    bad[2].x() = nan;
    EXPECT_FALSE(fit_rigid(kLayout, bad).valid);
}
