// The realistic bench's models against their closed forms and statistics.
#include "nirtrack/sim/realism.h"

#include <gtest/gtest.h>

#include <cmath>

#include "nirtrack/sim/nir_renderer.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double tilt_deg(const Eigen::Matrix3d& R) {
    return std::acos(std::clamp(R.col(2).dot(Eigen::Vector3d::UnitZ()), -1.0, 1.0)) * 180.0 / kPi;
}

TEST(Realism, TheIdealPresetHasNoneOfIt) {
    ScenarioOptions s;
    s.preset = "ideal";
    s.motion_path = "paper";
    const Rig rig = make_rig(s);
    EXPECT_TRUE(tool_rotation(s, rig.world_T_plenoptic.linear(), 12.3).isIdentity());
    for (const BuiltMarker& m : built_markers(s, 9)) {
        EXPECT_EQ(m.offset_mm.norm(), 0.0);
        EXPECT_EQ(m.radius_factor, 1.0);
        EXPECT_EQ(m.brightness_factor, 1.0);
    }
    EXPECT_EQ(flicker_factor(s, 0.001, 0.003), 1.0);
    EXPECT_EQ(exposure_substeps(s, 1.0, 0.05, 1000.0).size(), 1u);
    const NirLens lens(rig.nir, s);
    EXPECT_EQ(lens.vignetting(0, 0), 1.0);
    EXPECT_EQ(lens.defocus_diameter_px(300.0), 0.0);
    EXPECT_TRUE(sensor_pattern(s, 8, 8).dark_e_s == std::vector<float>(64, 0.0f));
}

// The fixture is mounted tilted; on a moving path it rocks and yaws, and its
// normal stays within 30 degrees of the plenoptic axis; when still it keeps
// the mount's tilt.
TEST(Realism, TheFixtureRotatesWithinThirtyDegrees) {
    ScenarioOptions s;
    s.motion_path = "static";
    const Rig rig = make_rig(s);
    const Eigen::Matrix3d Rp = rig.world_T_plenoptic.linear();
    EXPECT_NEAR(tilt_deg(tool_rotation(s, Rp, 5.0)), s.realism.mount_tilt_deg, 1e-9);
    s.motion_path = "paper";
    double most = 0, least = 90, yaw_most = 0;
    for (double t = 0; t < 400; t += 0.1) {
        const Eigen::Matrix3d R = tool_rotation(s, Rp, t);
        EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
        most = std::max(most, tilt_deg(R));
        least = std::min(least, tilt_deg(R));
        yaw_most = std::max(yaw_most, std::abs(std::atan2(R(1, 0), R(0, 0))) * 180 / kPi);
    }
    EXPECT_LE(most, 30.0);
    EXPECT_GT(most, 24.0);
    EXPECT_LT(least, 3.0);
    EXPECT_GT(yaw_most, 20.0);
}

// Markers as built: within the tolerance, different per marker, the same for
// one seed, different for another; the scene places them so.
TEST(Realism, MarkersAsBuiltDeviateWithinTheirTolerance) {
    ScenarioOptions s;
    const auto a = built_markers(s, 64), b = built_markers(s, 64);
    s.seed = 2;
    const auto c = built_markers(s, 64);
    double spread = 0;
    for (size_t k = 0; k < a.size(); ++k) {
        EXPECT_LE(std::abs(a[k].offset_mm.x()), s.realism.marker_position_tolerance_mm);
        EXPECT_LE(std::abs(a[k].offset_mm.y()), s.realism.marker_position_tolerance_mm);
        EXPECT_LE(std::abs(a[k].offset_mm.z()), s.realism.marker_height_tolerance_mm);
        EXPECT_LE(std::abs(a[k].radius_factor - 1), s.realism.marker_radius_tolerance);
        EXPECT_LE(std::abs(a[k].brightness_factor - 1), s.realism.marker_brightness_tolerance);
        EXPECT_EQ(a[k].offset_mm, b[k].offset_mm);
        EXPECT_NE(a[k].offset_mm, c[k].offset_mm);
        spread += a[k].offset_mm.x() * a[k].offset_mm.x();
    }
    // Uniform within +-0.1 mm: rms 0.1 / sqrt(3).
    EXPECT_NEAR(std::sqrt(spread / 64), 0.1 / std::sqrt(3.0), 0.015);
    s.seed = 1;
    s.motion_path = "static";
    s.marker_count = 4;
    const Rig rig = make_rig(s);
    const SceneState st = scene_at(s, rig, 0.0);
    const auto nominal = marker_layout(s);
    for (size_t k = 0; k < 4; ++k) {
        const Eigen::Vector3d in_tool = st.world_T_tool.inverse() * st.markers[k].position_world_mm;
        EXPECT_NEAR((in_tool - Eigen::Vector3d(nominal[k].x(), nominal[k].y(), 0)).norm(),
                    a[k].offset_mm.norm(), 1e-9);
        EXPECT_NEAR(st.markers[k].radius_mm, s.marker_radius_mm * a[k].radius_factor, 1e-12);
    }
}

// The lens: projection and its inverse agree; its extra terms are outside
// the plumb-bob model; vignetting is cos^4 of the field angle; the circle of
// confusion is the thin lens's, from the image distances.
TEST(Realism, TheNirLensIsAThinLensWithDistortionVignettingAndDefocus) {
    ScenarioOptions s;
    const Rig rig = make_rig(s);
    const NirLens lens(rig.nir, s);
    double most_off_plumb_bob = 0;
    for (double x : {0.0, 500.0, 1023.0, 2047.0}) {
        for (double y : {0.0, 300.0, 1087.0}) {
            const Eigen::Vector2d xn = lens.normalised({x, y});
            Eigen::Vector2d back, plumb_bob;
            ASSERT_TRUE(lens.project(Eigen::Vector3d(xn.x(), xn.y(), 1.0) * 250.0, back));
            EXPECT_NEAR((back - Eigen::Vector2d(x, y)).norm(), 0.0, 1e-6);
            ASSERT_TRUE(rig.nir.project(Eigen::Vector3d(xn.x(), xn.y(), 1.0), plumb_bob));
            most_off_plumb_bob = std::max(most_off_plumb_bob, (plumb_bob - back).norm());
            const double cos_theta = 1.0 / std::sqrt(1.0 + xn.squaredNorm());
            EXPECT_NEAR(lens.vignetting(x, y), std::pow(cos_theta, 4), 1e-12);
        }
    }
    EXPECT_GT(most_off_plumb_bob, 0.25);  // px, at the corners
    EXPECT_LT(most_off_plumb_bob, 2.0);
    EXPECT_EQ(lens.vignetting(rig.nir.cx_px, rig.nir.cy_px), 1.0);
    // Thin lens: image distance v(z) = 1 / (1/f - 1/z); the sensor at v(focus);
    // a point at z is a disc of diameter A |v(z) - v(focus)| / v(z).
    const double f = s.nir_focal_mm, A = f / s.realism.nir_f_number;
    const auto v = [f](double z) { return 1.0 / (1.0 / f - 1.0 / z); };
    EXPECT_EQ(lens.defocus_diameter_px(s.realism.nir_focus_mm), 0.0);
    for (double z : {230.0, 250.0, 272.0, 300.0}) {
        const double c_mm = A * std::abs(v(z) - v(s.realism.nir_focus_mm)) / v(z);
        EXPECT_NEAR(lens.defocus_diameter_px(z), c_mm / s.nir_pixel_mm, 1e-9) << z;
    }
    // 15 mm off focus at f/2: a few pixels.
    EXPECT_GT(lens.defocus_diameter_px(272.0), 3.0);
}

// The sensor's fixed pattern: PRNU and DSNU with the configured rms, hot and
// dead pixels at their rates, the same for one seed.
TEST(Realism, TheSensorsFixedPatternHasItsStatistics) {
    ScenarioOptions s;
    const int w = 1024, h = 512;
    const SensorPattern p = sensor_pattern(s, w, h), q = sensor_pattern(s, w, h);
    const double n = static_cast<double>(w) * h;
    double g = 0, g2 = 0, d = 0, d2 = 0;
    size_t normal = 0;
    for (size_t i = 0; i < p.gain.size(); ++i) {
        if (p.gain[i] == 0.0f || p.dark_e_s[i] > 10 * s.realism.dark_current_e_s) continue;
        g += p.gain[i];
        g2 += p.gain[i] * p.gain[i];
        d += p.dark_e_s[i];
        d2 += p.dark_e_s[i] * p.dark_e_s[i];
        ++normal;
    }
    g /= normal;
    d /= normal;
    EXPECT_NEAR(g, 1.0, 1e-3);
    EXPECT_NEAR(std::sqrt(g2 / normal - g * g), s.realism.prnu, 0.02 * s.realism.prnu);
    EXPECT_NEAR(d, s.realism.dark_current_e_s, 0.5);
    EXPECT_NEAR(std::sqrt(d2 / normal - d * d), s.realism.dsnu_e_s, 0.02 * s.realism.dsnu_e_s);
    // Poisson counts: within 5 sigma.
    const double hot = s.realism.hot_pixel_fraction * n, dead = s.realism.dead_pixel_fraction * n;
    EXPECT_NEAR(static_cast<double>(p.hot), hot, 5 * std::sqrt(hot));
    EXPECT_NEAR(static_cast<double>(p.dead), dead, 5 * std::sqrt(dead) + 1);
    EXPECT_TRUE(p.gain == q.gain && p.dark_e_s == q.dark_e_s);
}

// Rendered: the fixed pattern is the same in every frame, a hot pixel shows
// its dark signal, a dead one nothing; row noise differs between frames.
TEST(Realism, RenderedFramesCarryTheFixedPattern) {
    ScenarioOptions s;
    s.motion_path = "static";
    s.background_dn = 0.0;
    s.realism.ambient_dn = 0.0;
    s.realism.row_noise_e = 0.0;
    s.nir_noise = false;
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    std::vector<uint8_t> a(static_cast<size_t>(r.width()) * r.height()), b = a;
    SceneState scene = scene_at(s, rig, 0.0);
    scene.markers.clear();
    r.render(scene, 50000, 40, 0, a.data(), r.width());
    r.render(scene, 50000, 40, 7, b.data(), r.width());
    EXPECT_TRUE(a == b);
    const SensorPattern& p = r.sensor();
    const double k = s.dn_per_e_at_gain_40;
    size_t checked = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double expected = std::min(255.0, std::round(p.dark_e_s[i] * 0.05 * k));
        if (p.dark_e_s[i] > 10 * s.realism.dark_current_e_s) {
            EXPECT_NEAR(a[i], expected, 1.0);
            ++checked;
        }
        if (p.gain[i] == 0.0f) {
            EXPECT_EQ(a[i], 0);
        }
    }
    EXPECT_EQ(checked, p.hot);
    // Row noise: the rows' means move between frames by sqrt(2) x its rms
    // (plus the dither's 1/12 DN^2 each), far more than shot noise moves them.
    s.realism.row_noise_e = 30.0;
    s.background_dn = 50.0;
    s.nir_noise = true;
    NirRenderer rn(s, rig);
    rn.render(scene, 50000, 40, 0, a.data(), r.width());
    rn.render(scene, 50000, 40, 1, b.data(), r.width());
    double sum = 0, sum2 = 0;
    for (int y = 0; y < r.height(); ++y) {
        double diff = 0;
        for (int x = 0; x < r.width(); ++x)
            diff += int(a[static_cast<size_t>(y) * r.width() + x]) -
                    int(b[static_cast<size_t>(y) * r.width() + x]);
        diff /= r.width();
        sum += diff;
        sum2 += diff * diff;
    }
    const double row_dn = s.realism.row_noise_e * k, mean = sum / r.height();
    EXPECT_NEAR(std::sqrt(sum2 / r.height() - mean * mean), std::sqrt(2 * (row_dn * row_dn + 1.0 / 12)),
                0.1 * std::sqrt(2 * (row_dn * row_dn + 1.0 / 12)));
}

// The layer's thickness over the surface: mean 1 and the stated rms over a large area, its gradient
// the derivative, carried by the flow for blood and still for tissue; uniform on the ideal preset.
TEST(Realism, TheLayerVariesOverTheSurfaceAndBloodFlows) {
    ScenarioOptions s;
    s.occlusion_kind = "blood";
    const LayerFilm film(s);
    ASSERT_TRUE(film.active());
    EXPECT_NEAR(film.flow_mm_s().norm(), s.realism.blood_flow_mm_s, 1e-12);
    double sum = 0, sum2 = 0;
    int n = 0;
    for (double y = -300; y < 300; y += 0.73)
        for (double x = -300; x < 300; x += 0.73, ++n) {
            const double r = film.ratio(x, y, 0.0);
            sum += r;
            sum2 += r * r;
        }
    const double mean = sum / n, rms = std::sqrt(sum2 / n - mean * mean);
    EXPECT_NEAR(mean, 1.0, 0.03);
    EXPECT_NEAR(rms, s.realism.blood_thickness_variation, 0.1 * s.realism.blood_thickness_variation);
    // The pattern moves with the flow; elsewhere it changes over time.
    const Eigen::Vector2d v = film.flow_mm_s();
    for (double t : {0.5, 3.0, 17.0}) {
        EXPECT_NEAR(film.ratio(1.0 + v.x() * t, -2.0 + v.y() * t, t), film.ratio(1.0, -2.0, 0.0), 1e-9);
    }
    double changed = 0;
    for (int k = 0; k < 50; ++k)
        changed = std::max(changed, std::abs(film.ratio(1.0, -2.0, 0.1 * k) - film.ratio(1.0, -2.0, 0.0)));
    EXPECT_GT(changed, 0.1);
    // The gradient against central differences (away from the 0.1 floor).
    for (double x : {-3.0, 0.4, 2.2}) {
        Eigen::Vector2d g;
        const double r = film.ratio(x, 1.1, 2.0, &g);
        if (r <= 0.15) continue;
        const double h = 1e-5;
        EXPECT_NEAR(g.x(), (film.ratio(x + h, 1.1, 2.0) - film.ratio(x - h, 1.1, 2.0)) / (2 * h), 1e-5);
        EXPECT_NEAR(g.y(), (film.ratio(x, 1.1 + h, 2.0) - film.ratio(x, 1.1 - h, 2.0)) / (2 * h), 1e-5);
    }
    // Tissue: varies, does not flow.
    s.occlusion_kind = "tissue";
    const LayerFilm tissue(s);
    EXPECT_EQ(tissue.flow_mm_s().norm(), 0.0);
    EXPECT_EQ(tissue.ratio(1.0, 2.0, 5.0), tissue.ratio(1.0, 2.0, 0.0));
    EXPECT_NE(tissue.ratio(1.0, 2.0, 0.0), tissue.ratio(4.0, -3.0, 0.0));
    // None without a layer, or on the ideal preset.
    s.occlusion_kind = "none";
    EXPECT_FALSE(LayerFilm(s).active());
    s.occlusion_kind = "blood";
    s.preset = "ideal";
    EXPECT_FALSE(LayerFilm(s).active());
    EXPECT_EQ(LayerFilm(s).ratio(1.0, 2.0, 3.0), 1.0);
}

// The wet surface's glints add light, with or without a film over the surface (they are on its top):
// the frame with glints minus the one without is never negative and reaches tens of DN.
TEST(Realism, GlintsAddLightWithAndWithoutAFilm) {
    for (const char* layer : {"none", "blood"}) {
        ScenarioOptions s;
        s.motion_path = "static";
        s.occlusion_kind = layer;
        s.nir_noise = false;
        s.realism.mount_tilt_deg = 0.0;  // the surface faces the cameras: its micro-slopes mirror the ring
        const Rig rig = make_rig(s);
        ScenarioOptions dry = s;
        dry.realism.glint_peak_dn = 0.0;
        NirRenderer wet_r(s, rig), dry_r(dry, rig);
        std::vector<uint8_t> wet(static_cast<size_t>(wet_r.width()) * wet_r.height()), plain = wet;
        SceneState scene = scene_at(s, rig, 0.0);
        scene.markers.clear();
        wet_r.render(scene, 50000, 40, 0, wet.data(), wet_r.width());
        dry_r.render(scene, 50000, 40, 0, plain.data(), dry_r.width());
        int lowest = 0, highest = 0;
        for (size_t i = 0; i < wet.size(); ++i) {
            lowest = std::min(lowest, int(wet[i]) - int(plain[i]));
            highest = std::max(highest, int(wet[i]) - int(plain[i]));
        }
        EXPECT_GE(lowest, -1) << layer;  // (rounding)
        EXPECT_GT(highest, 20) << layer;
    }
}

// A still marker under flowing blood dims and brightens as the film's thickness over it changes: the
// light it adds to the frame is T^(ratio - 1) of what it adds under a uniform film (noise-free; the
// blur moves light, not its sum; the ramp across the marker adds its curvature, a few %).
TEST(Realism, AMarkerUnderFlowingBloodChangesItsBrightness) {
    ScenarioOptions s;
    s.motion_path = "static";
    s.occlusion_kind = "blood";
    s.nir_noise = false;
    s.background_dn = 0.0;
    s.realism.ambient_dn = 0.0;
    s.realism.row_noise_e = 0.0;
    s.realism.nir_surface = false;
    const Rig rig = make_rig(s);
    ScenarioOptions uniform = s;
    uniform.realism.blood_thickness_variation = 0.0;
    NirRenderer r(s, rig), u(uniform, rig);
    std::vector<uint8_t> frame(static_cast<size_t>(r.width()) * r.height());
    const auto light = [&](NirRenderer& renderer, SceneState scene, int k) {
        renderer.render(scene, 25000, 40, k, frame.data(), renderer.width());
        double sum = 0;
        for (uint8_t v : frame) sum += v;
        scene.markers.clear();
        renderer.render(scene, 25000, 40, k, frame.data(), renderer.width());
        for (uint8_t v : frame) sum -= v;
        return sum;
    };
    double lo = 1e9, hi = 0;
    for (int k = 0; k < 12; ++k) {
        const double t = 0.8 * k;
        const SceneState scene = scene_at(s, rig, t), flat = scene_at(uniform, rig, t);
        ASSERT_EQ(flat.markers[0].layer_ratio, 1.0);
        // One marker alone, so its light is the frame's.
        SceneState one = scene, one_flat = flat;
        one.markers.resize(1);
        one_flat.markers.resize(1);
        const double got = light(r, one, k), ref = light(u, one_flat, k);
        const double expected = ref * std::pow(s.blood_transmission, one.markers[0].layer_ratio - 1.0);
        EXPECT_NEAR(got, expected, 0.06 * expected) << "t " << t << " ratio " << one.markers[0].layer_ratio;
        lo = std::min(lo, got);
        hi = std::max(hi, got);
    }
    EXPECT_GT(hi / lo, 1.05);
}

// A 12-bit readout is the 8-bit one with 16 codes for each of its codes: the same frame (same noise)
// within the two roundings and the row offsets' dither, and every code of the low 4 bits in use.
TEST(Realism, ATwelveBitReadoutIsTheEightBitOneSixteenTimesFiner) {
    ScenarioOptions s;
    const Rig rig = make_rig(s);
    NirRenderer r(s, rig);
    std::vector<uint8_t> v8(static_cast<size_t>(r.width()) * r.height());
    std::vector<uint16_t> v12(v8.size());
    const SceneState scene = scene_at(s, rig, 1.0);
    const NirFrameTruth a = r.render(scene, 50000, 40, 3, v8.data(), r.width());
    const NirFrameTruth b = r.render12(scene, 50000, 40, 3, v12.data(), r.width());
    EXPECT_EQ(a.markers[0].peak_dn, b.markers[0].peak_dn);  // the truth stays on the 8-bit scale
    double sum8 = 0, sum12 = 0, worst = 0;
    std::vector<int> low(16, 0);
    for (size_t i = 0; i < v8.size(); ++i) {
        ASSERT_LE(v12[i], 4095);
        sum8 += v8[i];
        sum12 += v12[i];
        ++low[v12[i] & 15];
        if (v8[i] < 255 && v12[i] < 4095) worst = std::max(worst, std::abs(v12[i] / 16.0 - v8[i]));
    }
    EXPECT_LT(worst, 1.6);
    EXPECT_NEAR(sum12 / 16 / sum8, 1.0, 0.01);
    for (int c = 0; c < 16; ++c) EXPECT_GT(low[c], static_cast<int>(v8.size() / 32)) << "low code " << c;
}

// The lights' flicker averaged over an exposure, against its integral.
TEST(Realism, FlickerIsTheIntegralOfTheLightOverTheExposure) {
    ScenarioOptions s;
    const double f = s.realism.flicker_hz, m = s.realism.flicker_modulation;
    EXPECT_NEAR(flicker_factor(s, 0.0123, 5.0 / f), 1.0, 1e-12);  // whole periods
    EXPECT_NEAR(flicker_factor(s, 0.0, 0.25 / f), 1.0 + 2.0 * m / kPi, 1e-12);
    for (double t0 : {0.0, 0.0031, 0.017}) {
        for (double T : {0.001, 0.0042, 0.0333}) {
            double sum = 0;
            const int n = 20000;
            for (int i = 0; i < n; ++i) sum += 1.0 + m * std::cos(2 * kPi * f * (t0 + T * (i + 0.5) / n));
            EXPECT_NEAR(flicker_factor(s, t0, T), sum / n, 1e-6);
        }
    }
}

// The plenoptic frame of a fast scene is the mean of the still frames at its
// exposure's sub-steps (noise-free, within the 8-bit rounding), and differs
// from the still frame at its middle.
TEST(Realism, APlenopticFrameIntegratesTheMovingSceneOverItsExposure) {
    ScenarioOptions s;
    s.motion_path = "cardiac";
    s.plenoptic_noise = false;
    const Rig rig = make_rig(s);
    const double t = 0.8, T_us = 20000, T = 1e-6 * T_us;  // systole: ~70 mm/s, 1.4 mm in the exposure
    PlenopticRenderer blurred(s, rig);
    std::vector<uint8_t> frame(static_cast<size_t>(blurred.width()) * blurred.height());
    blurred.render(scene_at(s, rig, t), T_us, 10, 0, frame.data(), blurred.width());
    ScenarioOptions still = s;
    still.realism.plenoptic_motion_blur = false;
    PlenopticRenderer sharp(still, rig);
    std::vector<double> mean(frame.size(), 0.0);
    std::vector<uint8_t> sub(frame.size()), middle(frame.size());
    for (int k = 0; k < 3; ++k) {
        sharp.render(scene_at(still, rig, t + T * ((k + 0.5) / 3 - 0.5)), T_us, 10, 0, sub.data(),
                     sharp.width());
        for (size_t i = 0; i < sub.size(); ++i) mean[i] += sub[i] / 3.0;
        if (k == 1) middle = sub;
    }
    double worst = 0;
    size_t moved = 0;
    for (size_t i = 0; i < frame.size(); ++i) {
        worst = std::max(worst, std::abs(frame[i] - mean[i]));
        if (std::abs(int(frame[i]) - int(middle[i])) > 3) ++moved;
    }
    EXPECT_LE(worst, 1.0);
    EXPECT_GT(moved, frame.size() / 1000);  // 0.5 % of the pixels here (many are dark)
}

TEST(Realism, ExposureSubStepsAreFineEnoughForTheTravel) {
    ScenarioOptions s;
    const auto t = exposure_substeps(s, 2.0, 0.05, 1000.0);  // 50 px of travel
    ASSERT_EQ(t.size(), static_cast<size_t>(std::ceil(50.0 / s.realism.blur_step_px)));
    EXPECT_NEAR(t.front(), 2.0 - 0.025 + 0.025 / t.size(), 1e-12);
    double mean = 0;
    for (double x : t) mean += x / t.size();
    EXPECT_NEAR(mean, 2.0, 1e-12);
    EXPECT_EQ(exposure_substeps(s, 2.0, 0.05, 0.0).size(), 1u);
}

TEST(Realism, EachCameraStampsByItsOwnDriftingClock) {
    ScenarioOptions s;
    const int64_t start = 1'766'000'000'000'000'000LL;
    const DeviceClock nir = camera_clock(s, "nir", start);
    const DeviceClock plenoptic = camera_clock(s, "plenoptic", start);
    EXPECT_FALSE(nir.synchronised);
    // At the start, the camera's uptime; 1000 s later, 1000 s (1 + drift) more.
    EXPECT_EQ(nir.device_ns(start), 29'817'000'000'000LL);
    EXPECT_EQ(nir.device_ns(start + 1'000'000'000'000LL) - nir.device_ns(start), 1'000'023'000'000LL);
    EXPECT_EQ(plenoptic.device_ns(start + 1'000'000'000'000LL) - plenoptic.device_ns(start),
              999'983'000'000LL);
    // PTP-synchronised cameras, and the ideal preset: host time.
    s.realism.camera_ptp = true;
    EXPECT_TRUE(camera_clock(s, "nir", start).synchronised);
    EXPECT_EQ(camera_clock(s, "nir", start).device_ns(start + 5), start + 5);
    s.realism.camera_ptp = false;
    s.preset = "ideal";
    EXPECT_EQ(camera_clock(s, "plenoptic", start).device_ns(start + 5), start + 5);
}

}  // namespace
}  // namespace nirtrack::sim
