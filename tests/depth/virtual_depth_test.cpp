// Micro-lens grid geometry and virtual depth by matching: synthetic raw
// images with a known virtual depth, and a bench-rendered raw frame against
// the renderer's true depth.
#include "nirtrack/depth/virtual_depth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <tuple>

#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/still_average.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scene.h"

using namespace nirtrack;
using namespace nirtrack::depth;

namespace {
geometry::PlenopticGeometry bench() {
    return sim::plenoptic_preset("bench");
}

// A smooth random texture on the main-lens image plane (sensor px units).
double texture(const Eigen::Vector2d& p) {
    return 128 + 40 * std::sin(p.x() * 0.37 + 1.1) * std::cos(p.y() * 0.29 - 0.4) +
           30 * std::sin(p.x() * 0.11 + p.y() * 0.53) + 20 * std::cos(p.x() * 0.83 - p.y() * 0.21 + 2.0);
}

// Raw image of a fronto-parallel virtual image plane at virtual depth v0:
// pixel x of lens L sees the main-lens image point c_L + (x - c_L) v0.
std::vector<uint8_t> synthetic_raw(const geometry::PlenopticGeometry& g, double v0) {
    std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px, 0);
    const double r = 0.5 * g.micro_image_diameter_px;
    for (int y = 0; y < g.sensor_height_px; ++y) {
        for (int x = 0; x < g.sensor_width_px; ++x) {
            int i, j;
            const Eigen::Vector2d px(x, y);
            if (!g.nearest_lens(px, i, j)) continue;
            if ((px - g.micro_image_center_px(i, j)).norm() > r) continue;
            const Eigen::Vector2d c = g.lens_center_px(i, j);
            raw[static_cast<size_t>(y) * g.sensor_width_px + x] = static_cast<uint8_t>(
                std::clamp(std::lround(texture((c + (px - c) * v0) * (3.0 / v0))), 0L, 255L));
        }
    }
    return raw;
}
}  // namespace

TEST(MicroLensGrid, NeighboursBaselinesAndTypes) {
    const auto g = bench();
    const MicroLensGrid grid(g, 2.0);
    ASSERT_GT(grid.lenses().size(), 5000u);
    const int k = grid.index_of(40, 30);
    ASSERT_GE(k, 0);
    const Lens& l = grid.lenses()[k];
    std::map<int, int> rings;  // distance * 100 -> count
    for (const auto& nb : l.neighbours) {
        rings[static_cast<int>(std::lround(nb.distance_pitches * 100))]++;
        if (nb.distance_pitches < 1.01) {
            EXPECT_NE(grid.lenses()[nb.index].type, l.type);  // first ring: other types
        }
        EXPECT_NEAR(nb.baseline_px.norm(), nb.distance_pitches * g.lens_pitch_px(), 1e-9);
    }
    EXPECT_EQ(rings[100], 6);
    EXPECT_EQ(rings[173], 6);
    EXPECT_EQ(rings[200], 6);
    // Micro-image centres one pitch apart in a row; lens centres closer by D/(D+d).
    const Eigen::Vector2d a = g.micro_image_center_px(10, 10), b = g.micro_image_center_px(11, 10);
    EXPECT_NEAR((b - a).norm(), g.micro_image_pitch_px, 1e-9);
    EXPECT_NEAR((g.lens_center_px(11, 10) - g.lens_center_px(10, 10)).norm(), g.lens_pitch_px(), 1e-9);
    EXPECT_EQ(grid.index_of(-1, 0), -1);
}

TEST(VirtualDepth, SyntheticPlanesAtKnownDepth) {
    const auto g = bench();
    const MicroLensGrid grid(g, 2.0);
    for (double v0 : {2.6, 4.0, 6.5}) {
        const auto raw = synthetic_raw(g, v0);
        const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
        const auto depth = estimate_virtual_depth(view, grid, MatchParams{}, 2);
        int valid = 0, good = 0;
        for (const auto& d : depth) {
            if (!std::isfinite(d.v)) continue;
            ++valid;
            if (std::abs(d.v - v0) / v0 < 0.02) ++good;
        }
        EXPECT_GT(valid, static_cast<int>(0.9 * depth.size())) << v0;
        EXPECT_GT(good, static_cast<int>(0.95 * valid)) << v0;
    }
}

TEST(VirtualDepth, BenchRawFrameAgainstTrueDepth) {
    sim::ScenarioOptions s;
    s.motion_path = "static";
    const sim::Rig rig = sim::make_rig(s);
    sim::PlenopticRenderer r(s, rig);
    const auto& g = rig.plenoptic;
    std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
    std::vector<float> z;
    r.render(sim::scene_at(s, rig, 0.0), s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data(),
             g.sensor_width_px, &z);
    const MicroLensGrid grid(g, 2.0);
    const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
    const auto depth = estimate_virtual_depth(view, grid, MatchParams{}, 2);
    std::vector<double> rel;
    int textured = 0, valid = 0;
    for (size_t k = 0; k < depth.size(); ++k) {
        const Lens& l = grid.lenses()[k];
        const int x = static_cast<int>(std::lround(l.image_center_px.x())),
                  y = static_cast<int>(std::lround(l.image_center_px.y()));
        const float zt = z[static_cast<size_t>(y) * g.sensor_width_px + x];
        if (!std::isfinite(zt)) continue;
        const double vt = g.virtual_depth_of_z(zt);
        if (vt < MatchParams{}.v_min * 1.05 || vt > MatchParams{}.v_max * 0.95)
            continue;  // outside the search range (the table)
        if (depth[k].texture >= MatchParams{}.min_texture_dn) ++textured;
        if (!std::isfinite(depth[k].v)) continue;
        ++valid;
        rel.push_back(std::abs(depth[k].v - vt) / vt);
    }
    ASSERT_FALSE(rel.empty());
    std::sort(rel.begin(), rel.end());
    const double median = rel[rel.size() / 2], p90 = rel[rel.size() * 9 / 10];
    std::printf("bench raw frame: %d textured lenses, %d valid, |dv|/v median %.4f, p90 %.4f\n", textured,
                valid, median, p90);
    EXPECT_GT(valid, textured * 7 / 10);
    EXPECT_LT(median, 0.03);
}

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/sim/bench_outputs.h"

TEST(DepthProducts, BenchDepthImageAgainstTheTrueDepth) {
    sim::ScenarioOptions s;
    s.motion_path = "static";
    const sim::Rig rig = sim::make_rig(s);
    const msg::PlenopticDescription d = sim::plenoptic_description(rig);
    auto g = geometry_from_description(d);
    ASSERT_TRUE(g) << g.message();
    sim::PlenopticRenderer r(s, rig);
    std::vector<uint8_t> raw(static_cast<size_t>(g->sensor_width_px) * g->sensor_height_px);
    const sim::SceneState scene = sim::scene_at(s, rig, 0.0);
    r.render(scene, s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data(), g->sensor_width_px);
    const MicroLensGrid grid(*g, 2.0);
    const RawView view{raw.data(), g->sensor_width_px, g->sensor_height_px, g->sensor_width_px};
    const Vignetting vig = estimate_vignetting(view, grid);
    const auto lenses = estimate_virtual_depth(view, grid, MatchParams{}, 2, &vig);
    DepthProducts out;
    make_products(grid, lenses, view, vig, d, 0.5, out);
    const auto& img = out.image;
    std::vector<float> truth(img.depth_mm().size());
    std::vector<uint8_t> albedo(img.depth_mm().size());
    r.render_depth(scene, static_cast<int>(img.width_px()), static_cast<int>(img.height_px()), img.fx_px(),
                   img.fy_px(), img.cx_px(), img.cy_px(), truth.data(), albedo.data());
    double sq = 0;
    int n = 0, in_range = 0;
    std::vector<double> err;
    for (size_t i = 0; i < truth.size(); ++i) {
        if (!(truth[i] > 185 && truth[i] < 215)) continue;  // the 30 mm volume (not the table 40 mm below)
        ++in_range;
        if (!std::isfinite(img.depth_mm()[i])) continue;
        const double e = img.depth_mm()[i] - truth[i];
        err.push_back(std::abs(e));
        sq += e * e;
        ++n;
    }
    ASSERT_GT(n, 0);
    std::sort(err.begin(), err.end());
    const double rmse = std::sqrt(sq / n);
    std::printf(
        "depth image: %d of %d pixels in the volume valid (%.0f %%), RMSE %.3f mm, median %.3f, p90 %.3f mm, "
        "%d lenses\n",
        n, in_range, 100.0 * n / in_range, rmse, err[err.size() / 2], err[err.size() * 9 / 10],
        out.valid_lenses);
    EXPECT_EQ(out.points.point_count(), static_cast<uint32_t>(out.valid_lenses));
    EXPECT_GT(n, in_range * 9 / 10);  // the target: >= 90 % valid
    EXPECT_LT(rmse, 0.7);  // 0.43 here; the target (<= 0.5 mm over the volume) is depth_bench's figure
}

TEST(DepthProducts, ImpossibleDescriptionsAreRefused) {
    sim::ScenarioOptions s;
    const msg::PlenopticDescription good = sim::plenoptic_description(sim::make_rig(s));
    ASSERT_TRUE(geometry_from_description(good));
    auto d = good;
    d.main_lens_to_mla_mm(10);  // D + d < F
    auto r = geometry_from_description(d);
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("focal length"), std::string::npos);
    d = good;
    d.lens_types().pop_back();
    EXPECT_NE(geometry_from_description(d).message().find("2 lens types"), std::string::npos);
    d = good;
    d.micro_image_pitch_px(std::nan(""));
    EXPECT_FALSE(geometry_from_description(d));
    d = good;
    d.virtual_fx_px(0);
    EXPECT_FALSE(geometry_from_description(d));
}

// The search range must reach beyond the virtual depths of the model's valid
// range at both ends (the bench: 2.0 at 215 mm, 7.2 at 185 mm).
TEST(DepthProducts, SearchRangeBeyondTheWorkingRange) {
    sim::ScenarioOptions s;
    const msg::PlenopticDescription d = sim::plenoptic_description(sim::make_rig(s));
    EXPECT_NEAR(metric_v(d.metric(), d.metric().valid_z_max_mm()), 2.0, 0.05);
    EXPECT_NEAR(metric_z(d.metric(), metric_v(d.metric(), 200.0)), 200.0, 1e-9);
    const MatchParams defaults;
    EXPECT_EQ(search_range_warning(d, defaults.v_min, defaults.v_max), "");
    const std::string both = search_range_warning(d, 2.0, 8.0);  // the range until 2026-12-14
    EXPECT_NE(both.find("match.v_min 2.00"), std::string::npos) << both;
    EXPECT_NE(both.find("match.v_max 8.00"), std::string::npos) << both;
    EXPECT_EQ(search_range_warning(d, 1.5, 8.0).find("match.v_min"), std::string::npos);
    auto none = d;
    none.metric().kind("none");
    EXPECT_EQ(search_range_warning(none, 2.0, 8.0), "");
    EXPECT_TRUE(std::isnan(metric_v(none.metric(), 200.0)));
}

// The filter averages 1/v, the quantity the matching measures (its noise is
// symmetric there): estimates of 2.8 and 3.2 in equal numbers average to
// their harmonic mean 2.987, not to 3.0 (a mean of v is biased upwards by the
// noise; docs/depth.md). Agreement and outlier windows wide enough for both.
TEST(VirtualDepthFilter, AveragesInverseDepth) {
    const auto g = bench();
    MatchParams p;
    p.smooth_ratio = 0.2;
    p.outlier_ratio = 0.25;
    const MicroLensGrid grid(g, 1.8, p.smooth_pitches);
    // The same random pattern and its mirror (2.8 <-> 3.2): the mean of the
    // two medians cancels the pattern's local imbalance. A mean of v gives 3.0.
    const auto filtered_median = [&](bool mirror) {
        std::vector<LensDepth> d(grid.lenses().size());
        uint32_t s = 12345;
        for (LensDepth& l : d) {
            s = s * 1664525u + 1013904223u;
            l.v = ((s >> 16) & 1) != mirror ? 3.2f : 2.8f;
            l.confidence = 0.5f;
        }
        filter_virtual_depth(grid, p, d);
        return median_virtual_depth(d);
    };
    const double m = 0.5 * (filtered_median(false) + filtered_median(true));
    EXPECT_NEAR(m, 2.0 / (1 / 2.8 + 1 / 3.2), 0.002);
}

namespace {
// The synthetic raw image with Gaussian noise of variance k DN + f (and 8-bit
// rounding), inside the micro-images only.
std::vector<uint8_t> noisy(const geometry::PlenopticGeometry& g, std::vector<uint8_t> raw, double k, double f,
                           uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    for (uint8_t& p : raw) {
        if (p == 0) continue;
        p = static_cast<uint8_t>(std::clamp(std::lround(p + n(rng) * std::sqrt(k * p + f)), 1L, 255L));
    }
    (void)g;
    return raw;
}
}  // namespace

// The pixel noise model from the frame itself: on a smooth scene (a ramp
// from 40 to 190 DN across the sensor, which the operator does not see) it
// finds the noise that was added.
TEST(PixelNoise, EstimatedFromTheFrame) {
    const auto g = bench();
    const MicroLensGrid grid(g, 1.8);
    std::vector<uint8_t> ramp(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px, 0);
    const double r = 0.5 * g.micro_image_diameter_px;
    for (const Lens& l : grid.lenses()) {
        for (int y = static_cast<int>(l.image_center_px.y() - r);
             y <= static_cast<int>(l.image_center_px.y() + r); ++y) {
            for (int x = static_cast<int>(l.image_center_px.x() - r);
                 x <= static_cast<int>(l.image_center_px.x() + r); ++x) {
                if (x < 0 || y < 0 || x >= g.sensor_width_px || y >= g.sensor_height_px) continue;
                if ((Eigen::Vector2d(x, y) - l.image_center_px).norm() > r) continue;
                ramp[static_cast<size_t>(y) * g.sensor_width_px + x] =
                    static_cast<uint8_t>(40 + 150.0 * x / g.sensor_width_px);
            }
        }
    }
    const auto raw = noisy(g, ramp, 0.1, 0.5, 7);
    const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
    const PixelNoise n = estimate_pixel_noise(view, grid);
    ASSERT_TRUE(n.valid) << n.why;
    EXPECT_NEAR(n.dn_per_e, 0.1, 0.01);
    // Variance at a typical level (128 DN): 13.3 DN^2 (+ 1/12 of rounding).
    EXPECT_NEAR(n.dn_per_e * 128 + n.floor_dn2, 0.1 * 128 + 0.5 + 1.0 / 12, 0.7);
    // A flat black frame: nothing to fit, and it says so.
    const std::vector<uint8_t> black(raw.size(), 0);
    const PixelNoise none =
        estimate_pixel_noise({black.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, grid);
    EXPECT_FALSE(none.valid);
    EXPECT_NE(none.why.find("intensity levels"), std::string::npos) << none.why;
}

// The description's sensor noise at a frame's gain: K scales with the gain,
// the floor is the read noise through K plus 8-bit rounding; mono16 frames are
// matched on their high byte.
TEST(PixelNoise, FromTheDescriptionAtTheFramesGain) {
    msg::PlenopticDescription d;
    EXPECT_FALSE(noise_from_description(d, 10).valid);
    d.sensor_noise().dn_per_e(0.08);
    d.sensor_noise().reference_gain(10);
    d.sensor_noise().read_noise_e(8);
    const PixelNoise a = noise_from_description(d, 10), b = noise_from_description(d, 20),
                     c = noise_from_description(d, 0);
    ASSERT_TRUE(a.valid);
    EXPECT_DOUBLE_EQ(a.dn_per_e, 0.08);
    EXPECT_NEAR(a.floor_dn2, 0.64 * 0.64 + 1.0 / 12, 1e-12);
    EXPECT_DOUBLE_EQ(b.dn_per_e, 0.16);
    EXPECT_DOUBLE_EQ(c.dn_per_e, 0.08);  // no gain on the frame: the reference
    const PixelNoise w = noise_from_description(d, 10, 2);
    EXPECT_DOUBLE_EQ(w.dn_per_e, 0.08 / 256);
}

// The noise-corrected cost, on the bench's renders of the speckled board
// near the far end of the volume (z 211 mm, v ~ 2.5, where the micro-images
// overlap least): with the camera's noise model the median error of the
// lenses on the board is closer to the noise-free render's than without.
TEST(VirtualDepth, NoiseCorrectedCostRemovesTheNoiseBias) {
    sim::ScenarioOptions s;
    s.board_enabled = true;
    s.board_poses = {"500 0 211 0 0 90"};
    s.board_speckle = 0.5;  // the calibration scenario's (with 0.2 the correction overshoots: docs/depth.md)
    const sim::Rig rig = sim::make_rig(s);
    const auto& g = rig.plenoptic;
    const MicroLensGrid grid(g, 1.8);
    const auto median_error = [&](bool noise, const PixelNoise* model, double share = 1.0) {
        s.plenoptic_noise = noise;
        sim::PlenopticRenderer r(s, rig);
        std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
        std::vector<float> z;
        r.render(sim::scene_at(s, rig, 0.1), s.plenoptic_exposure_us, s.plenoptic_gain, 3, raw.data(),
                 g.sensor_width_px, &z);
        MatchParams p;
        // The sweep of docs/depth.md's measurement (before the wider default range): at this
        // depth its noise-induced bias is large enough to show the correction.
        p.v_min = 2.0;
        p.v_max = 8.0;
        p.steps = 30;
        if (model) {
            p.noise_dn_per_e = model->dn_per_e;
            p.noise_floor_dn2 = model->floor_dn2;
            p.noise_correction = share;
        }
        const auto d = estimate_virtual_depth(
            {raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, grid, p, 2);
        std::vector<double> e;
        for (size_t k = 0; k < d.size(); ++k) {
            const Eigen::Vector2d c = grid.lenses()[k].image_center_px;
            const float zt =
                z[static_cast<size_t>(std::lround(c.y())) * g.sensor_width_px + std::lround(c.x())];
            if (std::isfinite(d[k].v) && std::isfinite(zt))
                e.push_back(d[k].v / g.virtual_depth_of_z(zt) - 1);
        }
        EXPECT_GT(e.size(), 1000u);
        std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
        return e[e.size() / 2];
    };
    const PixelNoise model = noise_from_description(sim::plenoptic_description(rig, &s), s.plenoptic_gain);
    ASSERT_TRUE(model.valid);
    const double clean = median_error(false, nullptr), plain = median_error(true, nullptr),
                 corrected = median_error(true, &model), half = median_error(true, &model, 0.5);
    std::printf(
        "median relative error of v: noise-free %+.4f, noisy %+.4f, noisy corrected %+.4f (half: %+.4f)\n",
        clean, plain, corrected, half);
    EXPECT_LT(std::abs(corrected - clean), std::abs(plain - clean));
    EXPECT_LT(std::abs(half - clean), std::abs(plain - clean));
}

// The description file carries the sensor noise (optional section), and
// refuses impossible values with the key's name.
TEST(PixelNoise, DescriptionFileSensorNoise) {
    sim::ScenarioOptions s;
    const sim::Rig rig = sim::make_rig(s);
    const msg::PlenopticDescription d = sim::plenoptic_description(rig, &s);
    ASSERT_GT(d.sensor_noise().dn_per_e(), 0);
    const std::string path = ::testing::TempDir() + "/noise_description.yaml";
    ASSERT_TRUE(calibration::write_plenoptic_description(path, d, "test"));
    auto back = calibration::read_plenoptic_description(path);
    ASSERT_TRUE(back) << back.message();
    EXPECT_DOUBLE_EQ(back->sensor_noise().dn_per_e(), d.sensor_noise().dn_per_e());
    EXPECT_DOUBLE_EQ(back->sensor_noise().reference_gain(), d.sensor_noise().reference_gain());
    EXPECT_DOUBLE_EQ(back->sensor_noise().read_noise_e(), d.sensor_noise().read_noise_e());
    // Noise-free bench: no section, read back as unknown.
    s.plenoptic_noise = false;
    ASSERT_TRUE(calibration::write_plenoptic_description(path, sim::plenoptic_description(rig, &s), "test"));
    back = calibration::read_plenoptic_description(path);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->sensor_noise().dn_per_e(), 0);
    const std::string text = calibration::plenoptic_description_yaml(d, "test");
    for (const auto& [from, to, key] :
         {std::tuple{"dn_per_e: 0.08", "dn_per_e: -0.08", "sensor_noise.dn_per_e"},
          std::tuple{"reference_gain: 10", "reference_gain: 0", "reference_gain"},
          std::tuple{"  read_noise_e: 8\n", "\n", "sensor_noise.read_noise_e"}}) {
        std::string bad = text;
        const size_t at = bad.find(from);
        ASSERT_NE(at, std::string::npos) << from;
        bad.replace(at, std::strlen(from), to);
        std::ofstream(path) << bad;
        const auto r = calibration::read_plenoptic_description(path);
        EXPECT_FALSE(r) << key;
        if (!r) {
            EXPECT_NE(r.message().find(key), std::string::npos) << r.message();
        }
    }
}

// The bench's speckled calibration board at the far end of the volume (world
// z 186: 214 mm from the plenoptic camera, v ~ 2.1), rendered raw at a pose.
struct FarEndBoard {
    static constexpr const char* kPose = "500 0 186 0 0 90";
    sim::ScenarioOptions s = [] {
        sim::ScenarioOptions o;
        o.board_enabled = true;
        o.board_poses = {kPose};
        o.board_speckle = 0.5;
        return o;
    }();
    sim::Rig rig = sim::make_rig(s);
    std::vector<uint8_t> render(const std::string& pose, bool noise, uint64_t seed,
                                std::vector<float>* z = nullptr) {
        s.board_poses = {pose};
        s.plenoptic_noise = noise;
        sim::PlenopticRenderer r(s, rig);
        const auto& g = rig.plenoptic;
        std::vector<uint8_t> raw(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
        r.render(sim::scene_at(s, rig, 0.1), s.plenoptic_exposure_us, s.plenoptic_gain, seed, raw.data(),
                 g.sensor_width_px, z);
        return raw;
    }
};

// depth.average_still: the mean of the frames of a still scene (the bench's
// speckled board near the far end, noise on), restarted where the scene moves
// (the board by 0.5 mm), and only there; no noise model, no averaging.
TEST(StillAverage, MeanOfAStillSceneRestartsWhenItMoves) {
    FarEndBoard board;
    const sim::ScenarioOptions& s = board.s;
    const sim::Rig& rig = board.rig;
    const auto& g = rig.plenoptic;
    const auto render = [&](const std::string& pose, bool noise, uint64_t seed) {
        return board.render(pose, noise, seed);
    };
    // Mean squared difference over the columns x0 <= x < x1.
    const auto mse = [&](const uint8_t* a, const std::vector<uint8_t>& b, int x0 = 0, int x1 = -1) {
        if (x1 < 0) x1 = g.sensor_width_px;
        double e = 0;
        for (int y = 0; y < g.sensor_height_px; ++y) {
            for (int x = x0; x < x1; ++x) {
                const size_t i = static_cast<size_t>(y) * g.sensor_width_px + x;
                e += (a[i] - b[i]) * (a[i] - b[i]);
            }
        }
        return e / (static_cast<double>(x1 - x0) * g.sensor_height_px);
    };
    const PixelNoise model = noise_from_description(sim::plenoptic_description(rig, &s), s.plenoptic_gain);
    ASSERT_TRUE(model.valid);
    const std::string pose = FarEndBoard::kPose;
    const std::vector<uint8_t> clean = render(pose, false, 0);
    StillAverager avg(8);
    double first = 0, last = 0;
    for (uint64_t k = 1; k <= 10; ++k) {
        const std::vector<uint8_t> raw = render(pose, true, k);
        const RawView m =
            avg.add({raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, model);
        ASSERT_EQ(m.width, g.sensor_width_px);
        EXPECT_EQ(avg.frames(), std::min<int>(static_cast<int>(k), 8))
            << "frame " << k << ", ratio " << avg.last_ratio();
        if (k > 1) {
            EXPECT_LT(avg.last_ratio(), 1.3) << "frame " << k;
        }
        (k == 1 ? first : last) = mse(m.data, clean);
    }
    std::printf(
        "mean squared difference from the noise-free render: one frame %.3f DN^2, the mean %.3f DN^2\n",
        first, last);
    EXPECT_LT(last, 0.25 * first);
    EXPECT_EQ(avg.restarts(), 0u);
    // Something moves in the left quarter of the frame only (the board 0.5 mm
    // to the side there): the mean restarts there, and only there. Blocks that
    // do not restart changed by less than the noise (a uniform black square
    // looks the same moved), so the mean stays within a frame's noise of the
    // scene as it now is.
    const std::string aside_pose = "500 0.5 186 0 0 90";
    const std::vector<uint8_t> aside = render(aside_pose, true, 12),
                               aside_clean = render(aside_pose, false, 0);
    std::vector<uint8_t> part = render(pose, true, 13);
    for (int y = 0; y < g.sensor_height_px; ++y) {
        for (int x = 0; x < 256; ++x)
            part[static_cast<size_t>(y) * g.sensor_width_px + x] =
                aside[static_cast<size_t>(y) * g.sensor_width_px + x];
    }
    const RawView pm =
        avg.add({part.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, model);
    std::printf(
        "a move in the left quarter: %.0f %% of the blocks restarted; left quarter %.3f DN^2 from the moved "
        "scene, "
        "the rest %.3f from the still one\n",
        100 * avg.moved_share(), mse(pm.data, aside_clean, 0, 256), mse(pm.data, clean, 256));
    EXPECT_GT(avg.moved_share(), 0.08);
    EXPECT_LE(avg.moved_share(), 0.25);
    EXPECT_EQ(avg.frames(), 8);
    EXPECT_EQ(avg.restarts(), 1u);
    EXPECT_LT(mse(pm.data, aside_clean, 0, 256), first);
    EXPECT_LT(mse(pm.data, clean, 256), 0.25 * first);
    // The whole board 0.5 mm to the side.
    const std::vector<uint8_t> moved = render(aside_pose, true, 11);
    const RawView m =
        avg.add({moved.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, model);
    std::printf(
        "after a 0.5 mm move: ratio %.1f, %.0f %% of the blocks restarted, %.3f DN^2 from the moved scene\n",
        avg.last_ratio(), 100 * avg.moved_share(), mse(m.data, aside_clean));
    EXPECT_GT(avg.last_ratio(), 2.0);
    EXPECT_GT(avg.moved_share(), 0.4);
    EXPECT_EQ(avg.restarts(), 2u);
    EXPECT_LT(mse(m.data, aside_clean), first);
    // Without a noise model nothing is averaged: the frame itself comes back.
    const RawView same =
        avg.add({moved.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, PixelNoise{});
    EXPECT_EQ(same.data, moved.data());
    EXPECT_EQ(avg.frames(), 1);
    // Nor with one frame at most.
    StillAverager off(1);
    EXPECT_EQ(off.add({moved.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, model).data,
              moved.data());
}

// Why: the matching's noise-induced bias at low virtual depth (the far end,
// v ~ 2.1) falls with the mean of 8 still frames, towards the noise-free
// render's (docs/depth.md, "Averaging a still scene").
TEST(StillAverage, AveragingLowersTheFarEndBias) {
    FarEndBoard board;
    const sim::ScenarioOptions& s = board.s;
    const sim::Rig& rig = board.rig;
    const auto& g = rig.plenoptic;
    const MicroLensGrid grid(g, 1.8);
    std::vector<float> z;
    const auto render = [&](bool noise, uint64_t seed) {
        return board.render(FarEndBoard::kPose, noise, seed, &z);
    };
    const auto median_error = [&](const RawView& view) {
        const auto d = estimate_virtual_depth(view, grid, MatchParams{}, 2);
        std::vector<double> e;
        for (size_t k = 0; k < d.size(); ++k) {
            const Eigen::Vector2d c = grid.lenses()[k].image_center_px;
            const float zt =
                z[static_cast<size_t>(std::lround(c.y())) * g.sensor_width_px + std::lround(c.x())];
            if (std::isfinite(d[k].v) && std::isfinite(zt)) e.push_back(d[k].v - g.virtual_depth_of_z(zt));
        }
        EXPECT_GT(e.size(), 1000u);
        std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
        return e[e.size() / 2];
    };
    const PixelNoise model = noise_from_description(sim::plenoptic_description(rig, &s), s.plenoptic_gain);
    const std::vector<uint8_t> clean = render(false, 0);
    const double noise_free =
        median_error({clean.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px});
    StillAverager avg(8);
    std::vector<uint8_t> raw;
    RawView mean{};
    double single = 0;
    for (uint64_t k = 1; k <= 8; ++k) {
        raw = render(true, k);
        mean = avg.add({raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px}, model);
        if (k == 1) single = median_error(mean);
    }
    ASSERT_EQ(avg.frames(), 8);
    const double averaged = median_error(mean);
    std::printf("median error of v at z 214 mm: noise-free %+.4f, one frame %+.4f, the mean of 8 %+.4f\n",
                noise_free, single, averaged);
    EXPECT_GT(single - noise_free, 0.02);  // the bias this is for
    EXPECT_LT(std::abs(averaged - noise_free), 0.5 * std::abs(single - noise_free));
}
