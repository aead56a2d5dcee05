// The tool pose: rigid fit, automatic match, depth of missed markers, pose from one image.
#include "nirtrack/track/tool_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "nirtrack/track/assignment.h"
#include "nirtrack/track/background_model.h"
#include "nirtrack/track/blob_detector.h"
#include "nirtrack/track/depth_index.h"
#include "nirtrack/track/fusion3d.h"
#include "nirtrack/track/motion_imm.h"
#include "nirtrack/track/reidentify.h"
#include "nirtrack/track/tracker2d.h"
#include "test_image.h"

using namespace nirtrack;
using namespace nirtrack::track;
using nirtrack::track::test::TestImage;

namespace {
// The bench fixture's 8 mm square, tilted and off the axis at 250 mm.
tool::ToolDefinition square_fixture() {
    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {0, 1, 2, 3};
    d.layout_mm = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    return d;
}
Eigen::Isometry3d tilted_pose() {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(15, -10, 250);
    return pose;
}
}  // namespace

TEST(ToolFit, KnownPoseAndOneMarkerMissing) {
    const std::vector<Eigen::Vector3d> layout{{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 1}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(10, -20, 250);
    std::vector<Eigen::Vector3d> measured;
    for (const auto& m : layout) measured.push_back(pose * m);
    const geometry::RigidFit f = geometry::fit_rigid(layout, measured);
    ASSERT_TRUE(f.valid);
    EXPECT_LT(f.rms_mm, 1e-9);
    EXPECT_TRUE(f.pose.isApprox(pose, 1e-9));

    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {7, 8, 9, 10};
    d.layout_mm = layout;
    ToolEstimator est({d});
    std::map<uint32_t, Eigen::Vector3d> pos{{7, measured[0]}, {9, measured[2]}, {10, measured[3]}};
    const auto r = est.update(pos);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_TRUE(r[0].fit.valid);
    EXPECT_EQ(r[0].markers_used, 3);
    EXPECT_EQ(r[0].markers_expected, 4);
    EXPECT_TRUE(r[0].fit.pose.isApprox(pose, 1e-9));
    pos.erase(9);
    EXPECT_FALSE(est.update(pos)[0].fit.valid);  // 2 markers: no pose
}

TEST(ToolFit, AutoMatchFindsTheCorrespondence) {
    tool::ToolDefinition d;
    d.name = "t";
    d.auto_match = true;
    d.layout_mm = {{0, 0, 0}, {10, 0, 0}, {0, 6, 0}, {3, 3, 2}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(1, 2, 200);
    std::map<uint32_t, Eigen::Vector3d> pos{{3, pose * d.layout_mm[1]},
                                            {1, pose * d.layout_mm[0]},
                                            {5, pose * d.layout_mm[3]},
                                            {2, pose * d.layout_mm[2]}};
    ToolEstimator est({d});
    const auto r = est.update(pos);
    ASSERT_TRUE(r[0].fit.valid);
    EXPECT_EQ(est.tools()[0].marker_ids, (std::vector<int>{1, 3, 2, 5}));
}

// A tool's markers that a depth frame missed get their depth from the others:
// exact from 3 measured markers, from 2 with the tool's earlier rotation (it
// fixes the turn about their line, which 2 points leave free), none when the
// placed marker is not on its ray or too few markers were measured.
TEST(ToolFit, DepthOfMissedMarkersFromTheToolsOtherMarkers) {
    tool::ToolDefinition d;
    d.name = "fixture";
    d.marker_ids = {0, 1, 2, 3};
    d.layout_mm = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 0.3, 0).normalized()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(12, -7, 240);
    std::vector<Eigen::Vector3d> truth;
    for (const auto& m : d.layout_mm) truth.push_back(pose * m);
    const auto ray = [](const Eigen::Vector3d& p) {
        return Eigen::Vector3d(p.x() / p.z(), p.y() / p.z(), 1.0);
    };

    // 3 measured, 1 missed: the rigid fit places it; the fit's rotation is the next prior.
    ToolDepthResult r = depth_from_tool(d, {{0, truth[0]}, {1, truth[1]}, {2, truth[2]}},
                                        {{3, ray(truth[3])}}, std::nullopt, 2.0);
    EXPECT_EQ(r.measured, 3);
    ASSERT_EQ(r.z_mm.count(3), 1u);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 1e-9);
    ASSERT_TRUE(r.rotation);
    EXPECT_TRUE(r.rotation->isApprox(pose.linear(), 1e-9));

    // 2 measured (one side of the square), 2 missed: without a prior, nothing.
    const std::map<uint32_t, Eigen::Vector3d> pair{{0, truth[0]}, {2, truth[2]}};
    const std::map<uint32_t, Eigen::Vector3d> rays{{1, ray(truth[1])}, {3, ray(truth[3])}};
    EXPECT_TRUE(depth_from_tool(d, pair, rays, std::nullopt, 2.0).z_mm.empty());
    // With the right rotation: exact. The tool has moved since (a translation).
    r = depth_from_tool(d, pair, rays, pose.linear(), 2.0);
    ASSERT_EQ(r.z_mm.size(), 2u);
    EXPECT_NEAR(r.z_mm.at(1), truth[1].z(), 1e-9);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 1e-9);
    EXPECT_FALSE(r.rotation);
    // A prior 0.02 rad off about an axis across the pair: the pair is lined up again,
    // and the missed side is still within 0.2 mm (the turn about the pair's own line is
    // what the prior alone fixes).
    const Eigen::Matrix3d off =
        Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()).toRotationMatrix() * pose.linear();
    r = depth_from_tool(d, pair, rays, off, 2.0);
    ASSERT_EQ(r.z_mm.size(), 2u);
    EXPECT_NEAR(r.z_mm.at(1), truth[1].z(), 0.2);
    EXPECT_NEAR(r.z_mm.at(3), truth[3].z(), 0.2);

    // The missed marker is seen somewhere else than the layout puts it: no depth.
    const Eigen::Vector3d elsewhere = truth[3] + Eigen::Vector3d(5, 0, 0);
    EXPECT_TRUE(depth_from_tool(d, {{0, truth[0]}, {1, truth[1]}, {2, truth[2]}}, {{3, ray(elsewhere)}},
                                std::nullopt, 2.0)
                    .z_mm.empty());
    // One measured marker: nothing, prior or not.
    EXPECT_TRUE(depth_from_tool(d, {{0, truth[0]}}, rays, pose.linear(), 2.0).z_mm.empty());
}

// One image of a known layout is its pose: each marker's z from the
// layout's size and shape in the image, from a rough start; with centres
// 0.02 px noisy (the bench's) z scatters by ~0.05 mm at 250 mm, and the
// reported sigma says so.
TEST(ToolFit, PoseFromOneImageGivesEachMarkersZ) {
    const tool::ToolDefinition d = square_fixture();
    const Eigen::Isometry3d pose = tilted_pose();
    const double fx = 2909;
    const auto image = [&](double noise_px, uint32_t seed) {
        std::map<uint32_t, Eigen::Vector2d> n;
        uint32_t state = seed;
        const auto gauss = [&] {  // Box-Muller on a small LCG: the test is deterministic
            const auto uni = [&] {
                state = state * 1664525u + 1013904223u;
                return (static_cast<double>(state >> 8) + 0.5) / 16777216.0;
            };
            return std::sqrt(-2 * std::log(uni())) * std::cos(2 * M_PI * uni());
        };
        for (size_t i = 0; i < 4; ++i) {
            const Eigen::Vector3d X = pose * d.layout_mm[i];
            n[static_cast<uint32_t>(i)] = Eigen::Vector2d(X.x() / X.z() + noise_px / fx * gauss(),
                                                          X.y() / X.z() + noise_px / fx * gauss());
        }
        return n;
    };
    Eigen::Isometry3d start = pose;
    start.translation() += Eigen::Vector3d(1, -1, 5);
    start.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    ToolPnP r = pnp_tool(d, image(0, 1), start, 0.02 / fx);
    ASSERT_TRUE(r.valid) << r.why_invalid;
    EXPECT_LT(r.rms * fx, 1e-6);
    for (uint32_t i = 0; i < 4; ++i) EXPECT_NEAR(r.z_mm.at(i), (pose * d.layout_mm[i]).z(), 1e-6);
    EXPECT_TRUE(r.pose.isApprox(pose, 1e-6));

    double sq = 0, reported = 0;
    const int trials = 200;
    for (int k = 0; k < trials; ++k) {
        r = pnp_tool(d, image(0.02, 100 + k), start, 0.02 / fx);
        ASSERT_TRUE(r.valid);
        double mean_err = 0;
        for (uint32_t i = 0; i < 4; ++i) mean_err += (r.z_mm.at(i) - (pose * d.layout_mm[i]).z()) / 4;
        sq += mean_err * mean_err;
        reported += r.z_sigma_mm.at(0);
    }
    const double rms = std::sqrt(sq / trials);
    EXPECT_LT(rms, 0.1);
    EXPECT_GT(rms, 0.01);
    EXPECT_GT(reported / trials,
              0.5 * rms);  // the sigma of one marker's z is no smaller than the tool's spread
    // Three markers seen, four required: no pose.
    auto three = image(0, 1);
    three.erase(3);
    EXPECT_FALSE(pnp_tool(d, three, start, 0.02 / fx).valid);
    EXPECT_TRUE(pnp_tool(d, three, start, 0.02 / fx, 3).valid);
}

// Two of the four markers hidden (an instrument over them): with the rotation
// held from the last full pose, the other two give the translation, so every
// marker's z, the hidden ones' too; a rotation since then shows in the sigma.
TEST(ToolFit, TranslationWithHeldRotationFromTwoMarkers) {
    const tool::ToolDefinition d = square_fixture();
    const Eigen::Isometry3d pose = tilted_pose();
    const double fx = 2909;
    std::map<uint32_t, Eigen::Vector2d> seen;
    for (uint32_t i : {0u, 3u}) {
        const Eigen::Vector3d X = pose * d.layout_mm[i];
        seen[i] = X.head<2>() / X.z();
    }
    Eigen::Isometry3d last = pose;  // the last full pose: the same rotation, 6 mm elsewhere
    last.translation() += Eigen::Vector3d(2, -3, 5);
    ToolPnP r = pnp_tool_translation(d, seen, last, 0.02 / fx, 0.0);
    ASSERT_TRUE(r.valid) << r.why_invalid;
    EXPECT_LT(r.rms * fx, 1e-6);
    EXPECT_NEAR((r.pose.translation() - pose.translation()).norm(), 0.0, 1e-6);
    EXPECT_TRUE(r.pose.linear().isApprox(pose.linear(), 1e-12));
    for (uint32_t i : {0u, 3u}) EXPECT_NEAR(r.z_mm.at(i), (pose * d.layout_mm[i]).z(), 1e-6);
    EXPECT_EQ(r.z_mm.count(1), 0u);  // only the seen markers' z: the caller places the hidden ones
    const double still = r.z_sigma_mm.at(0);
    EXPECT_GT(still, 0.0);
    EXPECT_LT(still, 0.2);
    // Allowed to have turned by 0.05 rad since: the sigma grows by the lever arm (5.7 mm) x 0.05.
    r = pnp_tool_translation(d, seen, last, 0.02 / fx, 0.05);
    ASSERT_TRUE(r.valid);
    EXPECT_NEAR(r.z_sigma_mm.at(0), std::sqrt(still * still + std::pow(std::sqrt(32.0) * 0.05, 2)), 1e-6);
    // One marker gives no distance.
    seen.erase(3);
    EXPECT_FALSE(pnp_tool_translation(d, seen, last, 0.02 / fx, 0.0).valid);
}
