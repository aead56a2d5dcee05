#include "nirtrack/track/free_layout.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

using namespace nirtrack::track;

namespace {
// Four markers on a 2 x 2, 8 mm square (the bench's patch), as a depth frame
// would measure them: the square moved and turned, each point with white noise.
std::map<uint32_t, Eigen::Vector3d> snapshot(const Eigen::Isometry3d& pose, std::mt19937& rng,
                                             double noise_mm, bool with_fourth = true) {
    const Eigen::Vector3d square[4] = {{-4, -4, 0}, {4, -4, 0}, {-4, 4, 0}, {4, 4, 0}};
    std::normal_distribution<double> n(0.0, noise_mm);
    std::map<uint32_t, Eigen::Vector3d> out;
    for (uint32_t k = 0; k < (with_fourth ? 4u : 3u); ++k)
        out[k] = pose * square[k] + Eigen::Vector3d(n(rng), n(rng), n(rng));
    return out;
}

Eigen::Isometry3d moved(double t) {  // breathing-like: 10 mm along z, a small turn
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(2.0 * std::sin(t), 0.0, 250.0 + 5.0 * std::sin(1.6 * t));
    p.linear() = Eigen::AngleAxisd(0.05 * std::sin(t), Eigen::Vector3d::UnitX()).toRotationMatrix();
    return p;
}

double distance(const nirtrack::tool::ToolDefinition& t, size_t a, size_t b) {
    return (t.layout_mm[a] - t.layout_mm[b]).norm();
}
}  // namespace

TEST(FreeLayout, AveragesNoisySnapshotsOfAMovingSurface) {
    FreeLayout layout;
    std::mt19937 rng(3);
    EXPECT_FALSE(layout.as_tool("free"));
    EXPECT_EQ(layout.add_snapshot(0, snapshot(moved(0), rng, 0.4)), FreeLayoutUpdate::kStarted);
    EXPECT_FALSE(layout.as_tool("free"));  // one sample per point: not yet
    for (int k = 1; k < 100; ++k) {
        const int64_t stamp = k * 200'000'000LL;  // 5 Hz, 20 s
        EXPECT_EQ(layout.add_snapshot(stamp, snapshot(moved(0.2 * k), rng, 0.4)), FreeLayoutUpdate::kUpdated);
    }
    const auto tool = layout.as_tool("free");
    ASSERT_TRUE(tool);
    EXPECT_EQ(tool->marker_ids.size(), 4u);
    // The square's sides and diagonal to well under the single frame's 0.4 mm (tau 5 s: ~25 frames).
    EXPECT_NEAR(distance(*tool, 0, 1), 8.0, 0.15);
    EXPECT_NEAR(distance(*tool, 0, 2), 8.0, 0.15);
    EXPECT_NEAR(distance(*tool, 0, 3), 8.0 * std::sqrt(2.0), 0.15);
    EXPECT_NEAR(distance(*tool, 1, 2), 8.0 * std::sqrt(2.0), 0.15);
    EXPECT_LT(layout.last_fit_rms_mm(), 1.0);
}

TEST(FreeLayout, SkipsAnOutlierAndRestartsAPointThatMoved) {
    FreeLayoutParams params;
    FreeLayout layout(params);
    std::mt19937 rng(5);
    for (int k = 0; k < 20; ++k) layout.add_snapshot(k * 200'000'000LL, snapshot(moved(0.2 * k), rng, 0.1));
    const auto before = layout.as_tool("free");
    ASSERT_TRUE(before);
    // An instrument's depth in front of marker 3 (8 mm nearer the camera) for two frames: not averaged in.
    for (int k = 20; k < 22; ++k) {
        auto s = snapshot(moved(0.2 * k), rng, 0.1);
        s[3].z() -= 8.0;
        EXPECT_EQ(layout.add_snapshot(k * 200'000'000LL, s), FreeLayoutUpdate::kUpdated);
    }
    EXPECT_EQ(layout.outliers(), 2u);
    const auto during = layout.as_tool("free");
    ASSERT_TRUE(during);
    EXPECT_LT((during->layout_mm[3] - before->layout_mm[3]).norm(), 0.1);
    // The tissue under it moved for good: after restart_after snapshots the point starts there.
    for (int k = 22; k < 22 + params.restart_after + params.min_samples; ++k) {
        auto s = snapshot(moved(0.2 * k), rng, 0.1);
        s[3] +=
            moved(0.2 * k).linear() * Eigen::Vector3d(0, 0, 3.0);  // 3 mm off its old place on the surface
        layout.add_snapshot(k * 200'000'000LL, s);
    }
    const auto after = layout.as_tool("free");
    ASSERT_TRUE(after);
    ASSERT_EQ(after->marker_ids.size(), 4u);
    EXPECT_NEAR((after->layout_mm[3] - before->layout_mm[3]).norm(), 3.0, 0.3);
}

TEST(FreeLayout, NeedsThreeMarkersAndForgetsEndedOnes) {
    FreeLayout layout;
    std::mt19937 rng(7);
    auto two = snapshot(moved(0), rng, 0.1);
    two.erase(2);
    two.erase(3);
    EXPECT_EQ(layout.add_snapshot(0, two), FreeLayoutUpdate::kTooFew);
    EXPECT_EQ(layout.size(), 0u);
    for (int k = 0; k < 4; ++k) layout.add_snapshot(k * 200'000'000LL, snapshot(moved(0.2 * k), rng, 0.1));
    ASSERT_TRUE(layout.as_tool("free"));
    EXPECT_TRUE(layout.contains(3));
    // Three of the four seen: still fitted; the fourth keeps its place.
    EXPECT_EQ(layout.add_snapshot(5 * 200'000'000LL, snapshot(moved(1.0), rng, 0.1, false)),
              FreeLayoutUpdate::kUpdated);
    EXPECT_TRUE(layout.contains(3));
    layout.retain({0, 1, 2});  // marker 3's track ended
    EXPECT_FALSE(layout.contains(3));
    EXPECT_EQ(layout.as_tool("free")->marker_ids.size(), 3u);
    layout.retain({0, 1});
    EXPECT_FALSE(layout.as_tool("free"));
}

TEST(FreeLayout, MarkersThatDoNotMoveTogetherAreNotALayout) {
    FreeLayout layout;
    std::mt19937 rng(9);
    for (int k = 0; k < 6; ++k) layout.add_snapshot(k * 200'000'000LL, snapshot(moved(0), rng, 0.05));
    // Two markers now on a structure of their own, 8 mm along the surface from where the layout has
    // them: the best rigid fit leaves more than max_fit_rms_mm, so nothing is averaged in.
    auto s = snapshot(moved(0), rng, 0.05);
    s[2] += moved(0).linear() * Eigen::Vector3d(8.0, 0, 0);
    s[3] += moved(0).linear() * Eigen::Vector3d(8.0, 0, 0);
    const auto before = layout.as_tool("free");
    EXPECT_EQ(layout.add_snapshot(7 * 200'000'000LL, s), FreeLayoutUpdate::kRejected);
    const auto after = layout.as_tool("free");
    ASSERT_TRUE(before && after);
    for (size_t i = 0; i < 4; ++i) EXPECT_EQ(before->layout_mm[i], after->layout_mm[i]);
}
