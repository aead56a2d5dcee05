// Micro-lens grid geometry and virtual depth by matching: synthetic raw
// images with a known virtual depth, and a bench-rendered raw frame against
// the renderer's true depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "plenoptic_renderer.h"
#include "scene.h"
#include "virtual_depth.h"

using namespace nirtrack;
using namespace nirtrack::depth;

namespace {
geometry::PlenopticGeometry bench() { return sim::plenoptic_preset("bench"); }

// A smooth random texture on the main-lens image plane (sensor px units).
double texture(const Eigen::Vector2d& p) {
    return 128 + 40 * std::sin(p.x() * 0.37 + 1.1) * std::cos(p.y() * 0.29 - 0.4) + 30 * std::sin(p.x() * 0.11 + p.y() * 0.53) +
           20 * std::cos(p.x() * 0.83 - p.y() * 0.21 + 2.0);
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
            raw[static_cast<size_t>(y) * g.sensor_width_px + x] =
                static_cast<uint8_t>(std::clamp(std::lround(texture((c + (px - c) * v0) * (3.0 / v0))), 0L, 255L));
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
    r.render(sim::scene_at(s, rig, 0.0), s.plenoptic_exposure_us, s.plenoptic_gain, 0, raw.data(), g.sensor_width_px, &z);
    const MicroLensGrid grid(g, 2.0);
    const RawView view{raw.data(), g.sensor_width_px, g.sensor_height_px, g.sensor_width_px};
    const auto depth = estimate_virtual_depth(view, grid, MatchParams{}, 2);
    std::vector<double> rel;
    int textured = 0, valid = 0;
    for (size_t k = 0; k < depth.size(); ++k) {
        const Lens& l = grid.lenses()[k];
        const int x = static_cast<int>(std::lround(l.image_center_px.x())), y = static_cast<int>(std::lround(l.image_center_px.y()));
        const float zt = z[static_cast<size_t>(y) * g.sensor_width_px + x];
        if (!std::isfinite(zt)) continue;
        const double vt = g.virtual_depth_of_z(zt);
        if (vt < MatchParams{}.v_min * 1.05 || vt > MatchParams{}.v_max * 0.95) continue;  // outside the search range (the table)
        if (depth[k].texture >= MatchParams{}.min_texture_dn) ++textured;
        if (!std::isfinite(depth[k].v)) continue;
        ++valid;
        rel.push_back(std::abs(depth[k].v - vt) / vt);
    }
    ASSERT_FALSE(rel.empty());
    std::sort(rel.begin(), rel.end());
    const double median = rel[rel.size() / 2], p90 = rel[rel.size() * 9 / 10];
    std::printf("bench raw frame: %d textured lenses, %d valid, |dv|/v median %.4f, p90 %.4f\n", textured, valid, median, p90);
    EXPECT_GT(valid, textured * 7 / 10);
    EXPECT_LT(median, 0.03);
}

#include "bench_outputs.h"
#include "depth_image.h"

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
    r.render_depth(scene, static_cast<int>(img.width_px()), static_cast<int>(img.height_px()), img.fx_px(), img.fy_px(),
                   img.cx_px(), img.cy_px(), truth.data(), albedo.data());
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
    std::printf("depth image: %d of %d pixels in the volume valid (%.0f %%), RMSE %.3f mm, median %.3f, p90 %.3f mm, %d lenses\n",
                n, in_range, 100.0 * n / in_range, rmse, err[err.size() / 2], err[err.size() * 9 / 10], out.valid_lenses);
    EXPECT_EQ(out.points.point_count(), static_cast<uint32_t>(out.valid_lenses));
    EXPECT_GT(n, in_range * 9 / 10);  // issue 6: >= 90 % valid
    EXPECT_LT(rmse, 0.7);             // 0.43 here; the target (<= 0.5 mm over the volume) is depth_bench's figure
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
