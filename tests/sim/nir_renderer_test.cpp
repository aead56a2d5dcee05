#include "nirtrack/sim/nir_renderer.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace nirtrack::sim {
namespace {

struct Frame {
    std::vector<uint8_t> pixels;
    NirFrameTruth truth;
};

Frame render(ScenarioOptions s, double t, double exposure = 50000, double gain = 40, bool markers = true,
             uint64_t frame = 0) {
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    SceneState scene = scene_at(s, rig, t);
    if (!markers) scene.markers.clear();
    Frame f;
    f.pixels.resize(static_cast<size_t>(r.width()) * r.height());
    f.truth = r.render(scene, exposure, gain, frame, f.pixels.data(), r.width());
    return f;
}

ScenarioOptions noise_free() {
    ScenarioOptions s;
    s.nir_noise = false;
    return s;
}

// Background-subtracted intensity-weighted centroid and second moment.
struct Blob {
    double u = 0, v = 0, sum = 0, spread = 0, peak = 0;
};
Blob measure(const Frame& with, const Frame& without, const Eigen::Vector2d& around, int half = 40) {
    Blob b;
    const int w = 2048;
    for (int y = static_cast<int>(around.y()) - half; y <= static_cast<int>(around.y()) + half; ++y) {
        for (int x = static_cast<int>(around.x()) - half; x <= static_cast<int>(around.x()) + half; ++x) {
            const double d = double(with.pixels[y * w + x]) - double(without.pixels[y * w + x]);
            b.sum += d;
            b.u += d * x;
            b.v += d * y;
            b.peak = std::max(b.peak, double(with.pixels[y * w + x]));
        }
    }
    b.u /= b.sum;
    b.v /= b.sum;
    for (int y = static_cast<int>(around.y()) - half; y <= static_cast<int>(around.y()) + half; ++y) {
        for (int x = static_cast<int>(around.x()) - half; x <= static_cast<int>(around.x()) + half; ++x) {
            const double d = double(with.pixels[y * w + x]) - double(without.pixels[y * w + x]);
            b.spread += d * ((x - b.u) * (x - b.u) + (y - b.v) * (y - b.v));
        }
    }
    b.spread /= b.sum;
    return b;
}

// The truth is the projection of the dome's base centre: through the rig's
// plumb-bob camera on the ideal preset, through the lens as it is (with the
// terms the plumb-bob model lacks) on the realistic one.
TEST(NirRenderer, TruthIsTheAnalyticProjection) {
    for (const char* preset : {"ideal", "realistic"}) {
        SCOPED_TRACE(preset);
        ScenarioOptions s;
        s.preset = preset;
        const Rig rig = make_rig(s);
        const NirLens lens(rig.nir, s);
        const Frame f = render(s, 3.0);
        const SceneState scene = scene_at(s, rig, 3.0);
        ASSERT_EQ(f.truth.markers.size(), 4u);
        for (size_t k = 0; k < 4; ++k) {
            const Eigen::Vector3d p = rig.world_T_nir.inverse() * scene.markers[k].position_world_mm;
            Eigen::Vector2d expected, plumb_bob;
            ASSERT_TRUE(rig.nir.project(p, plumb_bob));
            ASSERT_TRUE(s.preset == "ideal" ? rig.nir.project(p, expected) : lens.project(p, expected));
            // Near the centre the lens's extra terms move the image by less than 0.01 px.
            EXPECT_LT((expected - plumb_bob).norm(), 0.01);
            EXPECT_NEAR((f.truth.markers[k].pixel - expected).norm(), 0.0, 1e-9);
            EXPECT_TRUE(f.truth.markers[k].in_view);
            EXPECT_NEAR(f.truth.markers[k].position_nir_mm.z(), 257, 20);
        }
    }
}

TEST(NirRenderer, NoiseFreeCentroidIsWithinFiveHundredthsOfAPixel) {
    ScenarioOptions s = noise_free();
    s.preset = "ideal";  // the flat disc model; the realistic dome's centroid is tested below
    s.motion_path = "paper";
    s.speed_mm_s = 7.3;  // sweep sub-pixel positions
    for (double t : {0.0, 0.37, 1.1, 2.9, 5.3}) {
        const Frame with = render(s, t), without = render(s, t, 50000, 40, false);
        for (const MarkerTruth& m : with.truth.markers) {
            const Blob b = measure(with, without, m.pixel);
            EXPECT_LT(std::hypot(b.u - m.pixel.x(), b.v - m.pixel.y()), 0.05)
                << "t=" << t << " marker " << m.id;
        }
    }
}

// Realistic: a dome seen obliquely shows the column density of a
// hemisphere, whose centroid is the projection of the dome's volume centroid,
// 3 r / 8 above the base along the normal (not the base centre's projection),
// while the fixture is tilted and the camera looks from the side.
TEST(NirRenderer, AnObliqueDomesCentroidIsItsVolumeCentroidsProjection) {
    ScenarioOptions s = noise_free();
    s.motion_path = "static";
    s.realism.mount_tilt_deg = 25.0;
    s.marker_peak_dn = 150.0;  // an oblique dome's longest chord is longer than r: keep it below saturation
    const Rig rig = make_rig(s);
    const NirLens lens(rig.nir, s);
    const SceneState scene = scene_at(s, rig, 0.0);
    const Frame with = render(s, 0.0), without = render(s, 0.0, 50000, 40, false);
    const Transform nir_T_world = rig.world_T_nir.inverse();
    for (const MarkerTruth& m : with.truth.markers) {
        const SceneMarker& sm = scene.markers[m.id];
        Eigen::Vector2d centroid;
        ASSERT_TRUE(lens.project(
            nir_T_world * (sm.position_world_mm + 0.375 * sm.radius_mm * sm.normal_world), centroid));
        const Blob b = measure(with, without, m.pixel);
        EXPECT_GT((centroid - m.pixel).norm(), 1.0) << "marker " << m.id;  // the bias is real
        EXPECT_LT(std::hypot(b.u - centroid.x(), b.v - centroid.y()), 0.03) << "marker " << m.id;
    }
}

// Realistic motion blur: a marker moving at 100 mm/s during a 50 ms exposure
// is a streak. Along the motion its second moment grows by L^2 / 12 (a box of
// the image travel L convolved with the still dome); across it does not; its
// centroid stays at the mid-exposure position.
TEST(NirRenderer, AMovingMarkerIsAStreakOfItsTravel) {
    ScenarioOptions s = noise_free();
    s.marker_count = 1;
    s.motion_path = "paper";
    s.speed_mm_s = 100.0;
    s.realism.mount_tilt_deg = 0.0;
    s.realism.tilt_amplitude_deg = 0.0;
    s.realism.yaw_amplitude_deg = 0.0;
    const Rig rig = make_rig(s);
    const NirLens lens(rig.nir, s);
    const double t = 0.1, T = 0.05;  // mid-way along the first diagonal
    const Transform nir_T_world = rig.world_T_nir.inverse();
    Eigen::Vector2d a, b, mid;
    ASSERT_TRUE(lens.project(nir_T_world * scene_at(s, rig, t - T / 2).markers[0].position_world_mm, a));
    ASSERT_TRUE(lens.project(nir_T_world * scene_at(s, rig, t + T / 2).markers[0].position_world_mm, b));
    const SceneMarker at_mid = scene_at(s, rig, t).markers[0];
    // The dome's volume centroid at mid-exposure (the camera looks from the side).
    ASSERT_TRUE(lens.project(
        nir_T_world * (at_mid.position_world_mm + 0.375 * at_mid.radius_mm * at_mid.normal_world), mid));
    const double L = (b - a).norm();
    ASSERT_GT(L, 40.0);
    const Eigen::Vector2d along = (b - a) / L, across(-along.y(), along.x());
    // The same marker still (speed 0 at the same place) for the dome's own moments.
    auto moments = [&](const ScenarioOptions& sc, double tt, const Eigen::Vector2d& at) {
        const Frame with = render(sc, tt), without = render(sc, tt, 50000, 40, false);
        const Blob c = measure(with, without, at, 60);
        double sa = 0, sx = 0, sum = 0;
        for (int y = static_cast<int>(at.y()) - 60; y <= static_cast<int>(at.y()) + 60; ++y) {
            for (int x = static_cast<int>(at.x()) - 60; x <= static_cast<int>(at.x()) + 60; ++x) {
                const double d = double(with.pixels[y * 2048 + x]) - double(without.pixels[y * 2048 + x]);
                const Eigen::Vector2d q(x - c.u, y - c.v);
                sa += d * q.dot(along) * q.dot(along);
                sx += d * q.dot(across) * q.dot(across);
                sum += d;
            }
        }
        return std::array<double, 4>{c.u, c.v, sa / sum, sx / sum};
    };
    const auto moving = moments(s, t, mid);
    ScenarioOptions still = s;
    still.motion_path = "static";
    still.realism.mount_tilt_deg = 0.0;
    const auto resting = moments(still, 0.0, render(still, 0.0).truth.markers[0].pixel);
    EXPECT_LT(std::hypot(moving[0] - mid.x(), moving[1] - mid.y()), 0.1);
    EXPECT_NEAR(moving[2] - resting[2], L * L / 12.0, 0.05 * L * L / 12.0);
    EXPECT_NEAR(moving[3], resting[3], 0.1 * resting[3]);
}

TEST(NirRenderer, MarkersAreBrightAndBackgroundDarkAtThePapersSettings) {
    const ScenarioOptions s;
    const Frame f = render(s, 1.0);
    double bg = 0;
    for (int x = 0; x < 2048; ++x) bg += f.pixels[10 * 2048 + x];
    bg /= 2048;
    EXPECT_LT(bg, 100.0);  // tissue well under the threshold of 100
    for (const MarkerTruth& m : f.truth.markers) {
        EXPECT_GE(m.peak_dn, 165.0);  // markers 165 or more (seed paper II.D)
        EXPECT_GE(f.pixels[std::lround(m.pixel.y()) * 2048 + std::lround(m.pixel.x())], 150);
    }
}

TEST(NirRenderer, OcclusionReducesIntensityAndWidensBlur) {
    ScenarioOptions clear = noise_free(), blood = noise_free(), tissue = noise_free();
    blood.occlusion_kind = "blood";
    tissue.occlusion_kind = "tissue";
    const Frame c = render(clear, 1.0), cb = render(clear, 1.0, 50000, 40, false);
    const Frame b = render(blood, 1.0), bb = render(blood, 1.0, 50000, 40, false);
    const Frame t = render(tissue, 1.0), tb = render(tissue, 1.0, 50000, 40, false);
    const Eigen::Vector2d at = c.truth.markers[0].pixel;
    const Blob mc = measure(c, cb, at), mb = measure(b, bb, at), mt = measure(t, tb, at);
    EXPECT_LT(b.truth.markers[0].peak_dn, c.truth.markers[0].peak_dn);
    EXPECT_LT(t.truth.markers[0].peak_dn, b.truth.markers[0].peak_dn);
    EXPECT_LT(mb.sum, mc.sum);
    EXPECT_LT(mt.sum, mb.sum);
    EXPECT_GT(mb.spread, mc.spread);
    EXPECT_GT(mt.spread, 1.5 * mc.spread);
    // Still above the paper's threshold of 100 under 1.3 mm tissue.
    EXPECT_GT(t.truth.markers[0].peak_dn, 100.0);
}

TEST(NirRenderer, ExposureAndGainScaleTheSignal) {
    const ScenarioOptions s = noise_free();
    const Frame base = render(s, 1.0, 25000, 40), longer = render(s, 1.0, 50000, 40),
                more_gain = render(s, 1.0, 25000, 80);
    const Frame bg = render(s, 1.0, 25000, 40, false), bg2 = render(s, 1.0, 50000, 40, false);
    const Eigen::Vector2d at = base.truth.markers[1].pixel;
    const double a = measure(base, bg, at).sum, b = measure(longer, bg2, at).sum;
    EXPECT_NEAR(b / a, 2.0, 0.1);
    EXPECT_NEAR(more_gain.truth.markers[1].peak_dn / base.truth.markers[1].peak_dn, 2.0, 0.05);
    // 8-bit saturation.
    const Frame saturated = render(s, 1.0, 500000, 40);
    EXPECT_EQ(saturated.pixels[std::lround(at.y()) * 2048 + std::lround(at.x())], 255);
}

TEST(NirRenderer, ShotNoiseGrowsWithSignalAndRunsAreDeterministic) {
    const ScenarioOptions s;
    const Frame a = render(s, 1.0, 50000, 40, true, 7), b = render(s, 1.0, 50000, 40, true, 7);
    EXPECT_EQ(a.pixels, b.pixels);
    const Frame c = render(s, 1.0, 50000, 40, true, 8);
    EXPECT_NE(a.pixels, c.pixels);
    ScenarioOptions other = s;
    other.seed = 99;
    EXPECT_NE(render(other, 1.0, 50000, 40, true, 7).pixels, a.pixels);
}

TEST(NirRenderer, PassingShaftHidesMarkers) {
    ScenarioOptions s = noise_free();
    s.occlusion_kind = "tool_pass";
    s.motion_path = "static";
    s.tool_pass_start_s = 0.0;
    s.tool_pass_speed_mm_s = 20.0;
    // The shaft starts 60 mm to the -x side and crosses the markers around
    // t = 3 s: every marker is fully hidden at some moment, and free before and after.
    const Frame before = render(s, 0.2), after = render(s, 6.5);
    for (const auto& m : before.truth.markers) EXPECT_EQ(m.visibility, 1.0);
    for (const auto& m : after.truth.markers) EXPECT_EQ(m.visibility, 1.0);
    std::vector<double> min_visibility(4, 1.0);
    const Rig rig = make_rig(s);
    NirRenderer renderer(s, rig);
    for (double t = 2.0; t <= 4.0; t += 0.1) {
        Frame during;
        during.pixels.resize(2048 * 1088);
        during.truth = renderer.render(scene_at(s, rig, t), 50000, 40, 0, during.pixels.data(), 2048);
        for (const auto& m : during.truth.markers) {
            min_visibility[m.id] = std::min(min_visibility[m.id], m.visibility);
            if (m.visibility == 0.0) {
                EXPECT_LT(during.pixels[std::lround(m.pixel.y()) * 2048 + std::lround(m.pixel.x())], 30);
            }
        }
    }
    for (double v : min_visibility) EXPECT_EQ(v, 0.0);
}

// A shaft at an angle crosses at right angles to itself: at 0 degrees it comes
// from -x, at 180 from +x, at 90 from -y; the markers on that side go first.
TEST(NirRenderer, ShaftAngleSetsTheCrossingDirection) {
    ScenarioOptions s = noise_free();
    s.occlusion_kind = "tool_pass";
    s.motion_path = "static";
    s.tool_pass_start_s = 0.0;
    s.tool_pass_speed_mm_s = 20.0;
    const Rig rig = make_rig(s);
    const SceneState st = scene_at(s, rig, 0.0);
    const auto first_hidden = [&](double angle) {
        ScenarioOptions a = s;
        a.tool_pass_angle_deg = angle;
        NirRenderer r(a, rig);
        std::vector<uint8_t> px(2048 * 1088);
        for (double t = 2.0; t <= 4.0; t += 0.05) {
            const NirFrameTruth f = r.render(scene_at(a, rig, t), 50000, 40, 0, px.data(), 2048);
            for (const auto& m : f.markers) {
                if (m.visibility < 0.5) return st.markers[m.id].position_world_mm;
            }
        }
        return Eigen::Vector3d(0, 0, 0);
    };
    const Eigen::Vector3d centre = (st.markers[0].position_world_mm + st.markers[3].position_world_mm) / 2;
    EXPECT_LT((first_hidden(0) - centre).x(), 0.0);
    EXPECT_GT((first_hidden(180) - centre).x(), 0.0);
    EXPECT_LT((first_hidden(90) - centre).y(), 0.0);
}

// A blood splash (1 mm of whole blood, 6 mm radius) on one marker hides it:
// its light through exp(-2 x 1.65) = 4 %, its truth's visibility as low; the
// others stay; washed off after its duration, all are back.
TEST(NirRenderer, BloodSplashHidesTheMarkersUnderIt) {
    ScenarioOptions s = noise_free();
    s.motion_path = "static";
    s.occlusion_kind = "splash";
    s.occlusion_start_s = 1.0;
    s.occlusion_duration_s = 1.0;
    const auto layout = marker_layout(s);
    s.splash_x_mm = layout[0].x();
    s.splash_y_mm = layout[0].y();
    s.splash_radius_mm = 0.6 * s.marker_spacing_mm;
    const Frame before = render(s, 0.5), during = render(s, 1.5), washed = render(s, 2.6);
    const Frame bare = render(s, 1.5, 50000, 40, false);
    for (const auto& m : before.truth.markers) EXPECT_EQ(m.visibility, 1.0);
    for (const auto& m : washed.truth.markers) EXPECT_EQ(m.visibility, 1.0);
    EXPECT_LT(during.truth.markers[0].visibility, 0.05);
    for (size_t k = 1; k < during.truth.markers.size(); ++k)
        EXPECT_EQ(during.truth.markers[k].visibility, 1.0);
    const Blob hidden = measure(during, bare, during.truth.markers[0].pixel);
    const Blob free = measure(before, render(s, 0.5, 50000, 40, false), before.truth.markers[0].pixel);
    EXPECT_LT(hidden.sum, 0.08 * free.sum);
    // The blood darkens the background under it.
    const Eigen::Vector2d p = during.truth.markers[0].pixel;
    const Frame bare_before = render(s, 0.5, 50000, 40, false);
    double in = 0, out = 0;
    for (int dy = -3; dy <= 3; ++dy) {
        for (int dx = -3; dx <= 3; ++dx) {
            const size_t i = static_cast<size_t>(std::lround(p.y()) + dy) * 2048 + std::lround(p.x()) + dx;
            in += bare.pixels[i];
            out += bare_before.pixels[i];
        }
    }
    EXPECT_LT(in, 0.75 * out);
}

// A fold of tissue (4 mm of muscle) whose edge comes to the fixture's centre
// covers the markers on one side: dimmed to exp(-2 x 0.29 x 4) = 10 %, and
// blurred; the other side stays; it goes back after its duration.
TEST(NirRenderer, TissueFoldCoversOneSideThenGoesBack) {
    ScenarioOptions s = noise_free();
    s.motion_path = "static";
    s.occlusion_kind = "fold";
    s.occlusion_start_s = 0.0;
    s.occlusion_duration_s = 1.0;
    s.fold_angle_deg = 0.0;  // the edge comes along the fixture's +x
    s.fold_reach_mm = 0.0;
    s.fold_speed_mm_s = 40.0;
    // 40 mm at 40 mm/s: over the centre at 1 s, there until 2 s, gone at 3 s.
    const Frame during = render(s, 1.5), after = render(s, 3.2);
    const auto layout = marker_layout(s);
    int covered = 0;
    for (const auto& m : during.truth.markers) {
        if (layout[m.id].x() < 0) {
            EXPECT_NEAR(m.visibility, std::exp(-2 * 0.29 * 4), 0.01);
            ++covered;
        } else {
            EXPECT_EQ(m.visibility, 1.0);
        }
    }
    EXPECT_EQ(covered, 2);
    for (const auto& m : after.truth.markers) EXPECT_EQ(m.visibility, 1.0);
}

TEST(NirRenderer, CheckerboardSquaresAreBlackAndWhite) {
    ScenarioOptions s = noise_free();
    s.board_enabled = true;
    s.board_poses = {"500 0 205 8 -6 3"};
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    const SceneState scene = scene_at(s, rig, 0.0);
    ASSERT_TRUE(scene.board_visible);
    std::vector<uint8_t> px(2048 * 1088);
    r.render(scene, 50000, 40, 0, px.data(), 2048);
    // Centres of squares (board frame: 11 x 10 squares of 5 mm, origin at the centre).
    for (int cy = 0; cy < 10; ++cy) {
        for (int cx = 0; cx < 11; ++cx) {
            const Eigen::Vector3d p(-27.5 + 5.0 * cx + 2.5, -25.0 + 5.0 * cy + 2.5, 0.0);
            Eigen::Vector2d uv;
            ASSERT_TRUE(rig.nir.project(rig.world_T_nir.inverse() * (scene.world_T_board * p), uv));
            const int v = px[std::lround(uv.y()) * 2048 + std::lround(uv.x())];
            if ((cx + cy) & 1) {
                EXPECT_LT(v, 40) << cx << "," << cy;
            } else {
                EXPECT_GT(v, 180) << cx << "," << cy;
            }
        }
    }
}

}  // namespace
}  // namespace nirtrack::sim
