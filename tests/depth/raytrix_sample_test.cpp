// Depth on the real Raytrix R42 sample: the RayCalibData XML mapped
// onto our description, the CPU backend on the real raw image, and the map
// checked for plausibility -- there is no ground truth, so: valid on most
// textured micro-images, inside the XML's virtual-depth ranges, smooth across
// the tilted surface (a plane explains most of the variance; neighbours
// agree), no lens-type bias and no micro-lens grid pattern in the map, and
// the lens types the XML names are the ones sharp where the scene is.
// The sample folder comes from NIRTRACK_RAYTRIX_SAMPLE (set by CMake when the
// shared data folder is present; this test is not built otherwise).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>

#include "nirtrack/common/image_file.h"
#include "nirtrack/depth/depth_engine.h"
#include "nirtrack/depth/depth_image.h"
#include "nirtrack/depth/depth_maps.h"
#include "nirtrack/depth/description_source.h"
#include "nirtrack/depth/lens_type_check.h"

namespace nirtrack::depth {
namespace {

const std::string kSample = NIRTRACK_RAYTRIX_SAMPLE;

struct Sample {
    PgmImage raw;
    msg::PlenopticDescription description;
    std::unique_ptr<MicroLensGrid> grid;
    std::vector<LensDepth> lenses;
    MatchParams params;
};

const Sample& sample() {
    static Sample sample_data = [] {
        Sample s;
        auto raw = read_image_file(kSample + "/sc2_klein.png");
        EXPECT_TRUE(raw) << raw.message();
        s.raw = *raw;
        auto file = DescriptionFile::load(kSample + "/sc2_klein.xml");
        EXPECT_TRUE(file) << file.message();
        auto d = file->for_frame(static_cast<uint32_t>(s.raw.width), static_cast<uint32_t>(s.raw.height));
        EXPECT_TRUE(d) << d.message();
        s.description = *d;
        std::tie(s.params.v_min, s.params.v_max) = *file->search_range();
        auto g = geometry_from_description(s.description);
        EXPECT_TRUE(g) << g.message();
        s.grid = std::make_unique<MicroLensGrid>(*g, 1.8, s.params.smooth_pitches);
        const RawView view{s.raw.data.data(), s.raw.width, s.raw.height, s.raw.width};
        DepthEngine engine(s.params, 2, "cpu");
        s.lenses = engine.estimate(view, *s.grid, estimate_vignetting(view, *s.grid));
        return s;
    }();
    return sample_data;
}

RawView view_of(const Sample& s) {
    return {s.raw.data.data(), s.raw.width, s.raw.height, s.raw.width};
}

TEST(RaytrixSample, TheXmlGridCoversTheImage) {
    const Sample& s = sample();
    ASSERT_EQ(s.raw.width, 964);
    ASSERT_EQ(s.raw.height, 670);
    // 964 x 670 px of 34.86 px hexagonal micro-images: about 600 whole ones.
    EXPECT_GT(s.grid->lenses().size(), 550u);
    EXPECT_LT(s.grid->lenses().size(), 640u);
    EXPECT_EQ(s.description.metric().kind().to_string(), "none");  // no main lens in the XML
}

TEST(RaytrixSample, ValidOnMostTexturedMicroImagesAndInsideTheXmlRanges) {
    const Sample& s = sample();
    int textured = 0, valid = 0;
    for (const LensDepth& l : s.lenses) {
        if (l.texture < s.params.min_texture_dn) continue;
        ++textured;
        if (!std::isfinite(l.v)) continue;
        ++valid;
        EXPECT_GE(l.v, 1.0);  // union of the three lens types' ranges: [1, 100]
        EXPECT_LE(l.v, 100.0);
    }
    ASSERT_GT(textured, 500);
    EXPECT_GE(valid, 0.9 * textured) << valid << " of " << textured;
}

struct PlaneFit {
    double r2 = 0;
    std::vector<double> residual;  // per valid lens, in lens order
    Eigen::Vector3d c;
};

PlaneFit fit_plane(const Sample& s) {
    std::vector<int> idx;
    for (size_t k = 0; k < s.lenses.size(); ++k) {
        if (std::isfinite(s.lenses[k].v)) idx.push_back(static_cast<int>(k));
    }
    Eigen::MatrixXd A(idx.size(), 3);
    Eigen::VectorXd b(idx.size());
    for (size_t n = 0; n < idx.size(); ++n) {
        const auto& c = s.grid->lenses()[static_cast<size_t>(idx[n])].image_center_px;
        A.row(static_cast<Eigen::Index>(n)) << 1.0, c.x(), c.y();
        b(static_cast<Eigen::Index>(n)) = s.lenses[static_cast<size_t>(idx[n])].v;
    }
    PlaneFit f;
    f.c = A.colPivHouseholderQr().solve(b);
    const Eigen::VectorXd r = b - A * f.c;
    f.r2 = 1.0 - r.squaredNorm() / (b.array() - b.mean()).square().sum();
    f.residual.assign(s.lenses.size(), std::nan(""));
    for (size_t n = 0; n < idx.size(); ++n)
        f.residual[static_cast<size_t>(idx[n])] = r(static_cast<Eigen::Index>(n));
    return f;
}

TEST(RaytrixSample, SmoothAcrossTheTiltedSurface) {
    const Sample& s = sample();
    const PlaneFit f = fit_plane(s);
    std::printf("plane fit: v = %.3f + %.5f x + %.5f y, R^2 %.3f\n", f.c(0), f.c(1), f.c(2), f.r2);
    EXPECT_GT(f.r2, 0.6);  // a plane explains most of the variance
    // Tilted: v changes across the image (not a constant).
    EXPECT_GT(std::hypot(f.c(1), f.c(2)) * 900, 0.5);
    // Neighbouring lenses agree: the median first-ring difference is small
    // against the depth (a noisy or patterned map has large ones).
    std::vector<double> diffs;
    for (size_t k = 0; k < s.lenses.size(); ++k) {
        if (!std::isfinite(s.lenses[k].v)) continue;
        for (const LensNeighbour& nb : s.grid->lenses()[k].nearby) {
            if (nb.distance_pitches > 1.01) break;
            const float w = s.lenses[static_cast<size_t>(nb.index)].v;
            if (std::isfinite(w) && nb.index > static_cast<int>(k))
                diffs.push_back(std::abs(w - s.lenses[k].v));
        }
    }
    ASSERT_GT(diffs.size(), 1000u);
    std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
    const double med = diffs[diffs.size() / 2];
    std::printf("median first-ring difference %.4f\n", med);
    EXPECT_LT(med, 0.05);
}

TEST(RaytrixSample, NoLensTypeBias) {
    const Sample& s = sample();
    const PlaneFit f = fit_plane(s);
    std::array<double, 3> sum{0, 0, 0};
    std::array<int, 3> n{0, 0, 0};
    double sq = 0;
    int all = 0;
    for (size_t k = 0; k < s.lenses.size(); ++k) {
        if (!std::isfinite(f.residual[k])) continue;
        const auto t = static_cast<size_t>(s.grid->lenses()[k].type);
        sum[t] += f.residual[k];
        ++n[t];
        sq += f.residual[k] * f.residual[k];
        ++all;
    }
    const double rms = std::sqrt(sq / all);
    for (size_t t = 0; t < 3; ++t) {
        ASSERT_GT(n[t], 100);
        std::printf("lens type %zu: mean residual %+.4f (residual RMS %.3f)\n", t, sum[t] / n[t], rms);
        EXPECT_LT(std::abs(sum[t] / n[t]), 0.15 * rms);
    }
}

// Mean amplitude of the map's residual (after a plane), in virtual-depth
// units, at the micro-lens grid's frequencies: the reciprocal lattice of the
// hexagonal grid (period: the row spacing) and of the same-type sub-lattice
// (what a lens-type bias would leave).
double grid_pattern_amplitude(const LensMap& m, const Eigen::Vector3d& plane, double pitch_px, double rot) {
    const double pi = 3.14159265358979323846;
    auto amplitude = [&](double kx, double ky) {
        std::complex<double> acc = 0;
        int n = 0;
        for (int y = 0; y < m.height; ++y) {
            for (int x = 0; x < m.width; ++x) {
                const float v = m.at(x, y);
                if (!std::isfinite(v)) continue;
                const double X = (x + 0.5) / m.scale - 0.5, Y = (y + 0.5) / m.scale - 0.5;
                const double r = v - (plane(0) + plane(1) * X + plane(2) * Y);
                acc += r * std::polar(1.0, -(kx * X + ky * Y));
                ++n;
            }
        }
        return 2 * std::abs(acc) / std::max(1, n);
    };
    double sum = 0;
    int n = 0;
    for (int q = 0; q < 3; ++q) {
        for (auto [mag, a0] : {std::pair{4 * pi / (std::sqrt(3.0) * pitch_px), pi / 6},
                               std::pair{4 * pi / (3 * pitch_px), 0.0}}) {
            const double a = rot + a0 + q * pi / 3;
            sum += amplitude(mag * std::cos(a), mag * std::sin(a));
            ++n;
        }
    }
    return sum / n;
}

TEST(RaytrixSample, NoMicroLensGridPatternInTheMap) {
    const Sample& s = sample();
    const PlaneFit f = fit_plane(s);
    double sq = 0;
    int nv = 0;
    for (double r : f.residual) {
        if (std::isfinite(r)) sq += r * r, ++nv;
    }
    const double rms = std::sqrt(sq / nv);  // how much the map varies beyond the plane
    std::vector<float> v(s.lenses.size());
    for (size_t k = 0; k < v.size(); ++k) v[k] = s.lenses[k].v;
    const auto& g = s.grid->geometry();
    const auto pattern = [&](const LensMap& m) {
        return grid_pattern_amplitude(m, f.c, g.micro_image_pitch_px, g.mla_rotation_rad) / rms;
    };
    const double map_pattern = pattern(interpolate_lens_values(*s.grid, v, 0.5));
    // Controls, to show the measure sees a pattern: the same estimates painted
    // as one hexagon per lens, and with a 0.1 bias on one lens type.
    LensMap painted = interpolate_lens_values(*s.grid, v, 0.5);
    for (int y = 0; y < painted.height; ++y) {
        for (int x = 0; x < painted.width; ++x) {
            int i = 0, j = 0;
            float& p = painted.value[static_cast<size_t>(y) * painted.width + x];
            if (!std::isfinite(p) || !g.nearest_lens({(x + 0.5) / 0.5 - 0.5, (y + 0.5) / 0.5 - 0.5}, i, j))
                continue;
            p = v[static_cast<size_t>(s.grid->index_of(i, j))];
        }
    }
    std::vector<float> biased = v;
    for (size_t k = 0; k < biased.size(); ++k) {
        if (s.grid->lenses()[k].type == 1) biased[k] += 0.1f;
    }
    const double painted_pattern = pattern(painted),
                 biased_pattern = pattern(interpolate_lens_values(*s.grid, biased, 0.5));
    std::printf(
        "grid-frequency amplitude / residual RMS (%.3f): map %.4f, painted hexagons %.4f, type bias 0.1: "
        "%.4f\n",
        rms, map_pattern, painted_pattern, biased_pattern);
    EXPECT_LT(map_pattern, 0.02);
    EXPECT_GT(painted_pattern, 0.02);
    EXPECT_GT(biased_pattern, 0.02);
}

TEST(RaytrixSample, TheXmlLensTypesAreSharpWhereTheSceneIs) {
    const Sample& s = sample();
    const double median_v = median_virtual_depth(s.lenses);
    const LensTypeSharpness sharp = lens_type_sharpness(view_of(s), *s.grid);
    bool consistent = false, checked = false;
    const std::string line = check_lens_types(s.description, sharp, median_v, &consistent, &checked);
    std::printf("%s\n", line.c_str());
    EXPECT_TRUE(checked);
    EXPECT_TRUE(consistent);
    // The other reading of the lens type offsets -- (1, 0) as the right
    // neighbour -- swaps the types of ids 1 and 2; the check must catch it.
    msg::PlenopticDescription swapped = s.description;
    const uint32_t a = swapped.lens_types()[1].type_index(), b = swapped.lens_types()[2].type_index();
    swapped.lens_types()[1].type_index(b);
    swapped.lens_types()[2].type_index(a);
    check_lens_types(swapped, sharp, median_v, &consistent, &checked);
    EXPECT_TRUE(checked);
    EXPECT_FALSE(consistent);
}

}  // namespace
}  // namespace nirtrack::depth
