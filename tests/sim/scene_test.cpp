#include "nirtrack/sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "nirtrack/sim/plenoptic_renderer.h"

namespace nirtrack::sim {
namespace {

TEST(Motion, PaperPathStaysInTheVolumeAtTheConfiguredSpeed) {
    ScenarioOptions s;
    s.motion_path = "paper";
    s.speed_mm_s = 10.0;
    const Rig rig = make_rig(s);
    const Eigen::Matrix3d plen_R_world = rig.world_T_plenoptic.linear().transpose();
    const double loop_s = paper_path_length_mm() / s.speed_mm_s;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (double t = 0; t < loop_s; t += 0.01) {
        const MotionSample m = motion_at(s, rig, t);
        const Eigen::Vector3d p = plen_R_world * m.offset_mm;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
        EXPECT_NEAR(m.velocity_mm_s.norm(), 10.0, 1e-9);
        const Eigen::Vector3d next = motion_at(s, rig, t + 1e-4).offset_mm;
        if ((next - m.offset_mm).norm() > 1e-6) {  // not at a turn
            EXPECT_NEAR((next - m.offset_mm).norm() / 1e-4, 10.0, 0.05);
        }
    }
    EXPECT_NEAR(hi.x() - lo.x(), 50.0, 0.1);
    EXPECT_NEAR(hi.y() - lo.y(), 50.0, 0.1);
    EXPECT_NEAR(hi.z() - lo.z(), 30.0, 0.1);
    // Each segment is a space diagonal: all three plenoptic axes move at once.
    const Eigen::Vector3d v = plen_R_world * motion_at(s, rig, 1.0).velocity_mm_s;
    EXPECT_GT(std::abs(v.x()), 1.0);
    EXPECT_GT(std::abs(v.y()), 1.0);
    EXPECT_GT(std::abs(v.z()), 1.0);
}

TEST(Motion, CardiacReachesAbout100MmPerSecond) {
    ScenarioOptions s;
    s.motion_path = "cardiac";
    const Rig rig = make_rig(s);
    double peak = 0;
    for (double t = 0; t < 1.6; t += 0.001) peak = std::max(peak, motion_at(s, rig, t).velocity_mm_s.norm());
    EXPECT_GT(peak, 70.0);
    EXPECT_LT(peak, 160.0);
}

TEST(Scene, MarkersAreSpacedAndAgeDecaysBrightness) {
    ScenarioOptions s;
    s.preset = "ideal";  // exact markers (as built: realism_test)
    s.marker_count = 4;
    s.marker_age_days = 7.0;
    const Rig rig = make_rig(s);
    const SceneState st = scene_at(s, rig, 0.0);
    ASSERT_EQ(st.markers.size(), 4u);
    EXPECT_NEAR(st.markers[0].brightness, 0.74, 1e-12);  // -26 % in 7 days
    for (size_t a = 0; a < 4; ++a) {
        for (size_t b = a + 1; b < 4; ++b) {
            EXPECT_GE((st.markers[a].position_world_mm - st.markers[b].position_world_mm).norm(), 5.0);
        }
    }
    s.marker_count = 64;
    EXPECT_EQ(scene_at(s, rig, 0.0).markers.size(), 64u);
}

TEST(Scene, BoardPosesParse) {
    Transform pose;
    ASSERT_TRUE(parse_pose("500 0 200 10 -5 90", pose));
    EXPECT_NEAR(pose.translation().x(), 500, 1e-12);
    EXPECT_FALSE(parse_pose("1 2 3", pose));
    EXPECT_FALSE(parse_pose("1 2 3 4 5 6 7", pose));
    double hold = -1;
    ASSERT_TRUE(parse_pose("500 0 200 10 -5 90 hold 2.5", pose, &hold));
    EXPECT_DOUBLE_EQ(hold, 2.5);
    ASSERT_TRUE(parse_pose("500 0 200 10 -5 90", pose, &hold));
    EXPECT_DOUBLE_EQ(hold, 0.0);
    EXPECT_FALSE(parse_pose("1 2 3 4 5 6 hold", pose));
    EXPECT_FALSE(parse_pose("1 2 3 4 5 6 hold 0", pose));
    EXPECT_FALSE(parse_pose("1 2 3 4 5 6 hold 2 x", pose));
}

// Each board pose stays for its own hold, or board.pose_period_s; the poses cycle.
TEST(Scene, BoardPosesHold) {
    ScenarioOptions s;
    s.board_enabled = true;
    s.board_pose_period_s = 1.0;
    s.board_poses = {"500 0 190 0 0 0 hold 3", "500 0 200 0 0 0", "500 0 210 0 0 0 hold 0.5"};  // cycle 4.5 s
    EXPECT_EQ(board_pose_index(s, 0.0), 0);
    EXPECT_EQ(board_pose_index(s, 2.99), 0);
    EXPECT_EQ(board_pose_index(s, 3.01), 1);
    EXPECT_EQ(board_pose_index(s, 4.2), 2);
    EXPECT_EQ(board_pose_index(s, 4.51), 0);
    const Rig rig = make_rig(s);
    EXPECT_NEAR(scene_at(s, rig, 4.2).world_T_board.translation().z(), 210, 1e-9);
    s.board_poses.clear();
    EXPECT_EQ(board_pose_index(s, 1.0), -1);
}

TEST(PlenopticRenderer, RawImageHasMicroImagesAndTrueDepthOfThePlate) {
    ScenarioOptions s;
    s.motion_path = "static";
    s.plenoptic_noise = false;
    const Rig rig = make_rig(s);
    PlenopticRenderer r(s, rig);
    std::vector<uint8_t> raw(static_cast<size_t>(r.width()) * r.height());
    std::vector<float> depth;
    r.render(scene_at(s, rig, 0.0), 20000, 10, 0, raw.data(), r.width(), &depth);
    const auto& g = rig.plenoptic;
    // Centre of a micro-image near the middle is lit; the gap between three
    // micro-images is dark.
    int i, j;
    ASSERT_TRUE(g.nearest_lens({r.width() / 2.0, r.height() / 2.0}, i, j));
    const Eigen::Vector2d c = g.micro_image_center_px(i, j);
    EXPECT_GT(raw[std::lround(c.y()) * r.width() + std::lround(c.x())], 20);
    const int below = (j & 1) ? i + 1 : i;  // odd rows are shifted right
    const Eigen::Vector2d gap = (g.micro_image_center_px(i, j) + g.micro_image_center_px(i + 1, j) +
                                 g.micro_image_center_px(below, j + 1)) /
                                3.0;
    EXPECT_EQ(raw[std::lround(gap.y()) * r.width() + std::lround(gap.x())], 0);
    // The plate is 200 mm in front of the plenoptic camera at the work centre.
    const float z = depth[std::lround(c.y()) * r.width() + std::lround(c.x())];
    EXPECT_NEAR(z, 200.0, 2.0);
    // Virtual depth there is within the volume's range (|v| >= 2).
    EXPECT_GT(g.virtual_depth_of_z(z), 2.0);
}

// The tissue surface's fast path (tabulated, separable) is the closed form,
// and its gradient is the surface's slope; outside the table it falls back.
TEST(Scene, TissueSurfaceHeightAndGradientAreTheClosedForm) {
    ScenarioOptions s;
    s.scene_kind = "tissue";
    s.tissue_bulge_mm = 1.5;
    const double t = 1.3;
    const double bulge = 1.5 * 0.5 * (1 - std::cos(2 * M_PI * t / s.tissue_bulge_period_s));
    const TissueSurface surface(s, t);
    for (double x : {-70.0, -21.987, -3.3, 0.0, 0.004, 7.77, 19.5, 63.99, 80.0}) {
        for (double y : {-65.0, -18.2, -0.5, 2.25, 21.0, 64.5}) {
            const double closed = 0.6 * std::sin(x * 0.21 + 0.4) * std::cos(y * 0.17 - 0.2) +
                                  bulge * std::exp(-(x * x + y * y) / (2 * 15.0 * 15.0));
            double hx = 0, hy = 0;
            const double h = surface.height(x, y, hx, hy);
            EXPECT_NEAR(h, closed, 1e-6) << x << ", " << y;
            EXPECT_NEAR(surface.height(x, y), closed, 1e-12);
            EXPECT_NEAR(surface_height_mm(s, x, y, t), closed, 1e-12);
            const double e = 1e-4;
            EXPECT_NEAR(hx, (surface.height(x + e, y) - surface.height(x - e, y)) / (2 * e), 1e-5)
                << x << ", " << y;
            EXPECT_NEAR(hy, (surface.height(x, y + e) - surface.height(x, y - e)) / (2 * e), 1e-5)
                << x << ", " << y;
        }
    }
    // The tool scene is flat.
    ScenarioOptions tool;
    double hx = 1, hy = 1;
    EXPECT_EQ(TissueSurface(tool, t).height(3, 4, hx, hy), 0.0);
    EXPECT_EQ(hx, 0.0);
    EXPECT_EQ(hy, 0.0);
}

// On the tissue patch, every rendered depth away from the marker domes lies on
// the surface at the frame's time (the per-ray Newton intersection converged).
TEST(PlenopticRenderer, TissueDepthLiesOnTheDeformedSurface) {
    ScenarioOptions s;
    s.scene_kind = "tissue";
    s.motion_path = "static";
    s.plenoptic_noise = false;
    const Rig rig = make_rig(s);
    PlenopticRenderer r(s, rig);
    const double t = 1.0;  // bulge at half its amplitude
    const SceneState scene = scene_at(s, rig, t);
    const int w = 160, h = 120;
    const double f = 600, cx = w / 2.0, cy = h / 2.0;
    std::vector<float> depth(static_cast<size_t>(w) * h);
    r.render_depth(scene, w, h, f, f, cx, cy, depth.data(), nullptr);
    const TissueSurface surface(s, t);
    const Transform tool_T_plenoptic = scene.world_T_tool.inverse() * rig.world_T_plenoptic;
    int checked = 0;
    double worst = 0;
    for (int y = 0; y < h; y += 4) {
        for (int x = 0; x < w; x += 4) {
            const double z = depth[static_cast<size_t>(y) * w + x];
            if (!std::isfinite(z)) continue;
            const Eigen::Vector3d ray((x - cx) / f, (y - cy) / f, 1.0);
            // The hit point: depth is the plenoptic frame's z.
            const Eigen::Vector3d p = tool_T_plenoptic * (ray * (z / ray.z()));
            if (std::abs(p.x()) > 21 || std::abs(p.y()) > 21) continue;  // table or the plate's edge
            bool on_dome = false;
            for (const SceneMarker& m : scene.markers) {
                on_dome |= (scene.world_T_tool.inverse() * m.position_world_mm - p).norm() <
                           s.marker_radius_mm + 0.5;
            }
            if (on_dome) continue;
            worst = std::max(worst, std::abs(p.z() - surface.height(p.x(), p.y())));
            ++checked;
        }
    }
    EXPECT_GT(checked, 200) << worst;
    EXPECT_LT(worst, 1e-4) << checked << " points";  // the depth is a float: ~1e-5 mm at 200 mm
}

}  // namespace
}  // namespace nirtrack::sim
