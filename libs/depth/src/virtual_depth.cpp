#include "nirtrack/depth/virtual_depth.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "nirtrack/depth/pixel_noise.h"

namespace nirtrack::depth {

namespace {
std::atomic<uint64_t> next_grid_id{0};
}  // namespace

MicroLensGrid::MicroLensGrid(const geometry::PlenopticGeometry& g, double max_ring_pitches,
                             double filter_pitches)
    : g_(g), id_(next_grid_id.fetch_add(1) + 1) {
    const double r = 0.5 * g.micro_image_diameter_px;
    index_.assign(static_cast<size_t>(g.mla_columns) * g.mla_rows, -1);
    for (int j = 0; j < g.mla_rows; ++j) {
        for (int i = 0; i < g.mla_columns; ++i) {
            const Eigen::Vector2d c = g.micro_image_center_px(i, j);
            if (c.x() - r < 0 || c.y() - r < 0 || c.x() + r > g.sensor_width_px - 1 ||
                c.y() + r > g.sensor_height_px - 1) {
                continue;
            }
            Lens l;
            l.i = i;
            l.j = j;
            l.type = g.lens_type(i, j);
            l.image_center_px = c;
            l.lens_center_px = g.lens_center_px(i, j);
            index_[static_cast<size_t>(j) * g.mla_columns + i] = static_cast<int>(lenses_.size());
            lenses_.push_back(l);
        }
    }
    const double pitch = g.lens_pitch_px();
    const double reach = std::max(max_ring_pitches, filter_pitches);
    const int span = static_cast<int>(std::ceil(reach)) + 1;
    for (Lens& l : lenses_) {
        for (int dj = -span; dj <= span; ++dj) {
            for (int di = -span; di <= span; ++di) {
                const int k = index_of(l.i + di, l.j + dj);
                if (k < 0 || (di == 0 && dj == 0)) continue;
                const Eigen::Vector2d b = lenses_[k].lens_center_px - l.lens_center_px;
                const double dist = b.norm() / pitch;
                if (dist <= max_ring_pitches + 1e-6) l.neighbours.push_back({k, b, dist});
                if (dist <= filter_pitches + 1e-6) l.nearby.push_back({k, b, dist});
            }
        }
        const auto nearest = [](const LensNeighbour& a, const LensNeighbour& b) {
            return a.distance_pitches < b.distance_pitches;
        };
        std::sort(l.neighbours.begin(), l.neighbours.end(), nearest);
        std::sort(l.nearby.begin(), l.nearby.end(), nearest);
    }
}

int MicroLensGrid::index_of(int i, int j) const {
    if (i < 0 || j < 0 || i >= g_.mla_columns || j >= g_.mla_rows) return -1;
    return index_[static_cast<size_t>(j) * g_.mla_columns + i];
}

float Vignetting::at(double radius_px) const {
    if (gain.empty()) return 1.0f;
    // Bin k holds the mean over [k, k+1) bin widths, i.e. the value at k + 0.5.
    const double t = std::max(0.0, radius_px / bin_px - 0.5);
    const size_t k = static_cast<size_t>(t);
    if (k + 1 >= gain.size()) return gain.back();
    const float f = static_cast<float>(t - static_cast<double>(k));
    return gain[k] + f * (gain[k + 1] - gain[k]);
}

Vignetting estimate_vignetting(const RawView& raw, const MicroLensGrid& grid) {
    Vignetting v;
    const double r = 0.5 * grid.geometry().micro_image_diameter_px;
    const size_t bins = static_cast<size_t>(std::ceil(r / v.bin_px)) + 1;
    std::vector<double> sum(bins, 0.0), count(bins, 0.0);
    for (const Lens& l : grid.lenses()) {
        const int x0 = static_cast<int>(std::floor(l.image_center_px.x() - r)),
                  x1 = static_cast<int>(std::ceil(l.image_center_px.x() + r));
        const int y0 = static_cast<int>(std::floor(l.image_center_px.y() - r)),
                  y1 = static_cast<int>(std::ceil(l.image_center_px.y() + r));
        for (int y = std::max(0, y0); y <= std::min(raw.height - 1, y1); ++y) {
            for (int x = std::max(0, x0); x <= std::min(raw.width - 1, x1); ++x) {
                const double d = std::hypot(x - l.image_center_px.x(), y - l.image_center_px.y());
                if (d > r) continue;
                const size_t k = std::min(bins - 1, static_cast<size_t>(d / v.bin_px));
                sum[k] += raw.at(x, y);
                count[k] += 1;
            }
        }
    }
    double peak = 0;
    std::vector<double> mean(bins, 0.0);
    for (size_t k = 0; k < bins; ++k) {
        mean[k] = count[k] > 0 ? sum[k] / count[k] : (k > 0 ? mean[k - 1] : 0.0);
        peak = std::max(peak, mean[k]);
    }
    // Bins near the centre hold few pixels: fill them from their neighbours.
    for (size_t k = bins; k-- > 0;) {
        if (count[k] < 8 && k + 1 < bins) mean[k] = mean[k + 1];
    }
    v.gain.resize(bins);
    for (size_t k = 0; k < bins; ++k)
        v.gain[k] = static_cast<float>(std::max(0.05, peak > 0 ? mean[k] / peak : 1.0));
    return v;
}

float PreparedImage::bilinear(double x, double y) const {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= width || y0 + 1 >= height) return -1.0f;
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    const float* r0 = data.data() + static_cast<size_t>(y0) * width + x0;
    const float* r1 = r0 + width;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

void prepare_image(const RawView& raw, const MicroLensGrid& grid, const Vignetting& vig, PreparedImage& out,
                   const std::vector<uint8_t>* matched, double presmooth, double noise_dn_per_e,
                   double noise_floor_dn2) {
    // The matched lenses and the neighbours they are matched against.
    std::vector<uint8_t> needed;
    if (matched) {
        needed = *matched;
        needed.resize(grid.lenses().size(), 0);
        for (size_t k = 0; k < needed.size() && k < matched->size(); ++k) {
            if (!(*matched)[k]) continue;
            for (const LensNeighbour& nb : grid.lenses()[k].neighbours)
                needed[static_cast<size_t>(nb.index)] = 1;
        }
    }
    const std::vector<uint8_t>* lenses = matched ? &needed : nullptr;
    out.width = raw.width;
    out.height = raw.height;
    out.data.assign(static_cast<size_t>(raw.width) * raw.height, 0.0f);
    // With a noise model: each prepared pixel's noise variance, through the
    // same (renormalised) taps.
    const bool noise = noise_dn_per_e > 0 || noise_floor_dn2 > 0;
    if (noise) {
        out.noise.assign(out.data.size(), 0.0f);
    } else {
        out.noise.clear();
    }
    const float nk = static_cast<float>(noise_dn_per_e), nf = static_cast<float>(noise_floor_dn2);
    const double r = 0.5 * grid.geometry().micro_image_diameter_px;
    const double r2 = r * r;
    // Gain by squared radius: no square root per tap.
    constexpr double kBin2 = 0.02;
    std::vector<float> gain(static_cast<size_t>(r2 / kBin2) + 2);
    for (size_t k = 0; k < gain.size(); ++k)
        gain[k] = vig.at(std::sqrt((static_cast<double>(k) + 0.5) * kBin2));
    // Separable [a, 1 - 2a, a] smoothing of the vignetting-corrected pixels
    // I / V inside the disc (weights renormalised at the rim): blur(I / V).
    // Not blur(I V) / blur(V): that V-weighted mean pulls the content of
    // every micro-image towards its centre (V falls off outwards), which
    // shortened the disparities and biased v by -0.097 on noise-free frames.
    // a = 0: raw / V.
    const float a = static_cast<float>(std::clamp(presmooth, 0.0, 0.33));
    const float k1[3] = {a, 1.0f - 2.0f * a, a};
    const int t = a > 0 ? 1 : 0;
    const auto& all = grid.lenses();
    for (size_t li = 0; li < all.size(); ++li) {
        if (lenses && !(*lenses)[li]) continue;
        const Lens& l = all[li];
        const double cx = l.image_center_px.x(), cy = l.image_center_px.y();
        const int y0 = std::max(0, static_cast<int>(std::ceil(cy - r))),
                  y1 = std::min(raw.height - 1, static_cast<int>(std::floor(cy + r)));
        for (int y = y0; y <= y1; ++y) {
            const double dy = y - cy;
            const double h2 = r2 - dy * dy;
            if (h2 < 0) continue;
            const double h = std::sqrt(h2);
            float* dst = out.data.data() + static_cast<size_t>(y) * raw.width;
            const int x0 = std::max(0, static_cast<int>(std::ceil(cx - h))),
                      x1 = std::min(raw.width - 1, static_cast<int>(std::floor(cx + h)));
            float* nd = noise ? out.noise.data() + static_cast<size_t>(y) * raw.width : nullptr;
            for (int x = x0; x <= x1; ++x) {
                float num = 0, den = 0, var = 0;
                for (int j = -t; j <= t; ++j) {
                    const int yy = y + j;
                    if (yy < 0 || yy >= raw.height) continue;
                    const uint8_t* src = raw.data + static_cast<size_t>(yy) * raw.stride;
                    const double ty = yy - cy;
                    for (int i = -t; i <= t; ++i) {
                        const int xx = x + i;
                        const double tx = xx - cx;
                        const double d2 = tx * tx + ty * ty;
                        if (d2 > r2 || xx < 0 || xx >= raw.width) continue;
                        const float wk = k1[j + 1] * k1[i + 1];
                        const float g = gain[std::min(gain.size() - 1, static_cast<size_t>(d2 / kBin2))];
                        num += wk * src[xx] / g;
                        den += wk;
                        if (nd) var += wk * wk * (nk * src[xx] + nf) / (g * g);
                    }
                }
                dst[x] = den > 1e-3f ? num / den : 0.0f;
                if (nd) nd[x] = den > 1e-3f ? var / (den * den) : 0.0f;
            }
        }
    }
}

MatchTables make_tables(const MicroLensGrid& grid) {
    MatchTables t;
    const auto& lenses = grid.lenses();
    t.lenses.resize(lenses.size());
    for (size_t k = 0; k < lenses.size(); ++k) {
        kernel::LensEntry& e = t.lenses[k];
        e.cx = static_cast<float>(lenses[k].image_center_px.x());
        e.cy = static_cast<float>(lenses[k].image_center_px.y());
        e.first_neighbour = static_cast<int>(t.neighbours.size());
        e.neighbour_count = static_cast<int>(lenses[k].neighbours.size());
        for (const LensNeighbour& nb : lenses[k].neighbours)
            e.first_ring_count += nb.distance_pitches < 1.01 ? 1 : 0;
        for (const LensNeighbour& nb : lenses[k].neighbours) {
            t.neighbours.push_back(
                {nb.index, static_cast<float>(nb.baseline_px.x()), static_cast<float>(nb.baseline_px.y())});
        }
    }
    return t;
}

void select_lenses(MatchTables& tables, const std::vector<uint8_t>* selected) {
    for (size_t k = 0; k < tables.lenses.size(); ++k) {
        tables.lenses[k].selected = !selected || (k < selected->size() && (*selected)[k]) ? 1 : 0;
    }
}

kernel::Config kernel_config(const MicroLensGrid& grid, const MatchParams& p) {
    kernel::Config c;
    c.w_min = static_cast<float>(1.0 / p.v_max);
    c.w_max = static_cast<float>(1.0 / p.v_min);
    const int steps = std::max(3, p.steps);
    c.coarse = std::clamp(steps / 3, 5, kernel::kMaxCoarse);
    c.fine = 3;
    const double r = 0.5 * grid.geometry().micro_image_diameter_px;
    // Bilinear taps lie within sqrt(2) px of a sample: keep them in the disc.
    c.radius = static_cast<float>(std::max(1.0, std::min(r * p.radius_fraction, r - 1.0)));
    c.min_texture = static_cast<float>(p.min_texture_dn);
    c.min_confidence = static_cast<float>(p.min_confidence);
    c.min_overlap = p.min_overlap_px;
    c.fixed_support = p.fixed_support ? 1 : 0;
    c.edge = p.edge_samples ? 1 : 0;
    c.coarse_first_ring = p.coarse_first_ring ? 1 : 0;
    const double a = std::clamp(p.presmooth, 0.0, 0.33);
    c.noise_a = static_cast<float>(2 * a * a + (1 - 2 * a) * (1 - 2 * a));
    c.noise_c = static_cast<float>(2 * a * (1 - 2 * a));
    return c;
}

std::vector<LensDepth> to_lens_depth(const std::vector<kernel::Output>& raw) {
    std::vector<LensDepth> out(raw.size());
    for (size_t k = 0; k < raw.size(); ++k) {
        out[k].v = raw[k].v;
        out[k].confidence = raw[k].confidence;
        out[k].texture = raw[k].texture;
        out[k].neighbours_used = static_cast<uint8_t>(std::clamp(raw[k].neighbours_used, 0, 255));
    }
    return out;
}

std::vector<LensDepth> match_prepared(const PreparedImage& image, const MatchTables& tables,
                                      const kernel::Config& c, int threads) {
    const size_t n = tables.lenses.size();
    std::vector<kernel::Output> raw(n);
    const kernel::Image img = image.view();
    const auto run = [&](size_t a, size_t b) {
        for (size_t k = a; k < b; ++k) {
            raw[k] = kernel::match_lens(img, tables.lenses.data(), tables.neighbours.data(), c,
                                        static_cast<int>(k));
        }
    };
    threads = std::max(1, threads);
    if (threads == 1 || n < 64) {
        run(0, n);
    } else {
        // Interleaved blocks: the selected (targeted) lenses cluster, so
        // contiguous halves would leave one thread idle.
        std::atomic<size_t> next{0};
        constexpr size_t kBlock = 32;
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t) {
            pool.emplace_back([&] {
                for (size_t a = next.fetch_add(kBlock); a < n; a = next.fetch_add(kBlock))
                    run(a, std::min(n, a + kBlock));
            });
        }
        for (auto& th : pool) th.join();
    }
    return to_lens_depth(raw);
}

namespace {
// Median over each lens and its valid first-ring neighbours: neighbouring
// micro-images see nearly the same surface, so this removes most matching
// noise while keeping depth edges (a median does not blur them).
// A single lens's relative noise in this frame, from the first-ring pairs:
// 1.4826 x the median relative difference / sqrt(2) (robust: depth edges
// are a minority of pairs); 0 with too few pairs.
double relative_lens_noise(const MicroLensGrid& grid, const std::vector<LensDepth>& d) {
    std::vector<float> diffs;
    for (size_t k = 0; k < d.size(); ++k) {
        if (!std::isfinite(d[k].v)) continue;
        for (const LensNeighbour& nb : grid.lenses()[k].nearby) {
            if (nb.distance_pitches > 1.01) break;
            const float w = d[static_cast<size_t>(nb.index)].v;
            if (nb.index > static_cast<int>(k) && std::isfinite(w))
                diffs.push_back(2.0f * std::abs(w - d[k].v) / (w + d[k].v));
        }
    }
    if (diffs.size() < 20) return 0.0;
    std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
    return 1.4826 * diffs[diffs.size() / 2] / std::sqrt(2.0);
}

void median_filter_impl(const MicroLensGrid& grid, const MatchParams& p, std::vector<LensDepth>& d) {
    // Estimates agree when within smooth_ratio, or smooth_sigmas times this
    // frame's lens noise where that is larger: a noisy frame (far from the
    // camera, little light) is averaged as much as its noise needs, a clean
    // one keeps its depth edges.
    const double ratio = std::max(p.smooth_ratio, p.smooth_sigmas * relative_lens_noise(grid, d));
    std::vector<float> filtered(d.size(), std::numeric_limits<float>::quiet_NaN());
    std::vector<float> vals;
    std::vector<std::pair<float, float>> near;  // (v, confidence) within smooth_pitches
    for (size_t k = 0; k < d.size(); ++k) {
        if (!std::isfinite(d[k].v)) continue;
        vals.clear();
        near.clear();
        vals.push_back(d[k].v);
        near.emplace_back(d[k].v, d[k].confidence);
        for (const LensNeighbour& nb : grid.lenses()[k].nearby) {
            if (nb.distance_pitches > p.smooth_pitches + 1e-6) break;
            if (!std::isfinite(d[nb.index].v)) continue;
            if (nb.distance_pitches < 1.01) vals.push_back(d[nb.index].v);
            near.emplace_back(d[nb.index].v, d[nb.index].confidence);
        }
        if (vals.size() < 3) continue;  // isolated estimate: not trusted
        std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
        const float m = vals[vals.size() / 2];
        if (std::abs(d[k].v - m) > p.outlier_ratio * m) continue;
        // Confidence-weighted mean of the nearby estimates that agree with the
        // median (a surface, not across a depth edge).
        // The mean is taken of 1/v, what the matching measures (its noise is
        // symmetric there; 1/v of it is skewed, and a mean of v biased upwards).
        double sw = 0, sv = 0;
        for (const auto& [v, c] : near) {
            if (std::abs(v - m) > ratio * m) continue;
            const double w = std::max(1e-3f, c);
            sw += w;
            sv += w / v;
        }
        filtered[k] = sw > 0 && sv > 0 ? static_cast<float>(sw / sv) : m;
    }
    for (size_t k = 0; k < d.size(); ++k) d[k].v = filtered[k];
}
}  // namespace

float median_virtual_depth(const std::vector<LensDepth>& depth) {
    std::vector<float> vs;
    vs.reserve(depth.size());
    for (const LensDepth& l : depth) {
        if (std::isfinite(l.v)) vs.push_back(l.v);
    }
    if (vs.empty()) return std::numeric_limits<float>::quiet_NaN();
    std::nth_element(vs.begin(), vs.begin() + vs.size() / 2, vs.end());
    return vs[vs.size() / 2];
}

void filter_virtual_depth(const MicroLensGrid& grid, const MatchParams& p, std::vector<LensDepth>& depth) {
    if (p.median_filter) median_filter_impl(grid, p, depth);
}

std::vector<LensDepth> estimate_virtual_depth(const RawView& raw, const MicroLensGrid& grid,
                                              const MatchParams& p, int threads, const Vignetting* vignetting,
                                              const std::vector<uint8_t>* selected) {
    const Vignetting vig = vignetting ? *vignetting : estimate_vignetting(raw, grid);
    PreparedImage image;
    double k = p.noise_dn_per_e, f = p.noise_floor_dn2;
    if (p.noise_auto) {
        const PixelNoise n = estimate_pixel_noise(raw, grid);
        k = n.valid ? n.dn_per_e : 0.0;
        f = n.valid ? n.floor_dn2 : 0.0;
    }
    prepare_image(raw, grid, vig, image, selected, p.presmooth, p.noise_correction * k,
                  p.noise_correction * f);
    MatchTables tables = make_tables(grid);
    select_lenses(tables, selected);
    std::vector<LensDepth> out = match_prepared(image, tables, kernel_config(grid, p), threads);
    filter_virtual_depth(grid, p, out);
    return out;
}

}  // namespace nirtrack::depth
