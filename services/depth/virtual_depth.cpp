#include "virtual_depth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

namespace nirtrack::depth {

float RawView::bilinear(double x, double y) const {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= width || y0 + 1 >= height) return std::numeric_limits<float>::quiet_NaN();
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    const uint8_t* r0 = data + static_cast<size_t>(y0) * stride + x0;
    const uint8_t* r1 = r0 + stride;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

MicroLensGrid::MicroLensGrid(const geometry::PlenopticGeometry& g, double max_ring_pitches) : g_(g) {
    const double r = 0.5 * g.micro_image_diameter_px;
    index_.assign(static_cast<size_t>(g.mla_columns) * g.mla_rows, -1);
    for (int j = 0; j < g.mla_rows; ++j) {
        for (int i = 0; i < g.mla_columns; ++i) {
            const Eigen::Vector2d c = g.micro_image_center_px(i, j);
            if (c.x() - r < 0 || c.y() - r < 0 || c.x() + r > g.sensor_width_px - 1 || c.y() + r > g.sensor_height_px - 1) {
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
    const int span = static_cast<int>(std::ceil(max_ring_pitches)) + 1;
    for (Lens& l : lenses_) {
        for (int dj = -span; dj <= span; ++dj) {
            for (int di = -span; di <= span; ++di) {
                const int k = index_of(l.i + di, l.j + dj);
                if (k < 0 || (di == 0 && dj == 0)) continue;
                const Eigen::Vector2d b = lenses_[k].lens_center_px - l.lens_center_px;
                const double dist = b.norm() / pitch;
                if (dist > max_ring_pitches + 1e-6) continue;
                l.neighbours.push_back({k, b, dist});
            }
        }
        std::sort(l.neighbours.begin(), l.neighbours.end(),
                  [](const LensNeighbour& a, const LensNeighbour& b) { return a.distance_pitches < b.distance_pitches; });
    }
}

int MicroLensGrid::index_of(int i, int j) const {
    if (i < 0 || j < 0 || i >= g_.mla_columns || j >= g_.mla_rows) return -1;
    return index_[static_cast<size_t>(j) * g_.mla_columns + i];
}

namespace {

struct Pixel {
    float dx, dy, value;  // offset from the lens's micro-image centre
};

void estimate_range(const RawView& raw, const MicroLensGrid& grid, const MatchParams& p, const Vignetting& vig,
                    const std::vector<uint8_t>* selected, size_t begin, size_t end, std::vector<LensDepth>& out) {
    const auto& lenses = grid.lenses();
    const double r_use = 0.5 * grid.geometry().micro_image_diameter_px * p.radius_fraction;
    const double r2 = r_use * r_use;
    const double overlap_limit2 = (1.6 * r_use) * (1.6 * r_use);
    const double w_min = 1.0 / p.v_max, w_max = 1.0 / p.v_min;
    const int steps = std::max(3, p.steps);
    std::vector<Pixel> ref;
    std::vector<double> valid_costs;  // the coarse sweep's finite costs (for the confidence)
    valid_costs.reserve(static_cast<size_t>(steps));
    for (size_t li = begin; li < end; ++li) {
        const Lens& L = lenses[li];
        LensDepth& res = out[li];
        res.v = std::numeric_limits<float>::quiet_NaN();
        if (selected && !(*selected)[li]) continue;
        // Reference pixels and the texture test.
        ref.clear();
        const int x0 = static_cast<int>(std::floor(L.image_center_px.x() - r_use));
        const int x1 = static_cast<int>(std::ceil(L.image_center_px.x() + r_use));
        const int y0 = static_cast<int>(std::floor(L.image_center_px.y() - r_use));
        const int y1 = static_cast<int>(std::ceil(L.image_center_px.y() + r_use));
        double sum = 0, sq = 0;
        for (int y = y0; y <= y1; ++y) {
            for (int x = x0; x <= x1; ++x) {
                const double dx = x - L.image_center_px.x(), dy = y - L.image_center_px.y();
                if (dx * dx + dy * dy > r2 || x < 0 || y < 0 || x >= raw.width || y >= raw.height) continue;
                const float g = raw.at(x, y) * vig.inverse_at_sq(dx * dx + dy * dy);
                ref.push_back({static_cast<float>(dx), static_cast<float>(dy), g});
                sum += g;
                sq += static_cast<double>(g) * g;
            }
        }
        if (ref.size() < 8) continue;
        const double mean = sum / ref.size();
        res.texture = static_cast<float>(std::sqrt(std::max(0.0, sq / ref.size() - mean * mean)));
        if (res.texture < p.min_texture_dn) continue;

        // Cost of an inverse virtual depth w: overlap-weighted mean of
        // (1 - ZNCC) over the neighbours both micro-images of which see enough
        // common pixels; NaN if none.
        int used_max = 0;
        const auto cost_at = [&](double w) {
            double num = 0, den = 0;
            int used = 0;
            for (const LensNeighbour& nb : L.neighbours) {
                const Lens& N = lenses[nb.index];
                // x in L  <->  x + b (1 - w) in N; in N's micro-image frame:
                // offset_N = offset_L + b (1 - w) - (m_N - m_L).
                const Eigen::Vector2d shift = nb.baseline_px * (1.0 - w) - (N.image_center_px - L.image_center_px);
                // Two discs of radius r_use whose centres are |shift| apart share
                // too few pixels beyond ~1.6 r_use: skip without looking.
                if (shift.squaredNorm() > overlap_limit2) continue;
                float sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
                int n = 0;
                for (const Pixel& px : ref) {
                    const double ox = px.dx + shift.x(), oy = px.dy + shift.y();
                    const double o2 = ox * ox + oy * oy;
                    if (o2 > r2) continue;
                    const float b = raw.bilinear(N.image_center_px.x() + ox, N.image_center_px.y() + oy) * vig.inverse_at_sq(o2);
                    if (!std::isfinite(b)) continue;
                    const float a = px.value;
                    sa += a;
                    sb += b;
                    saa += a * a;
                    sbb += b * b;
                    sab += a * b;
                    ++n;
                }
                if (n < p.min_overlap_px) continue;
                const double va = saa - static_cast<double>(sa) * sa / n, vb = sbb - static_cast<double>(sb) * sb / n;
                if (va <= 1e-6 || vb <= 1e-6) continue;
                const double ncc = (sab - static_cast<double>(sa) * sb / n) / std::sqrt(va * vb);
                num += n * (1.0 - ncc);
                den += n;
                ++used;
            }
            used_max = std::max(used_max, used);
            return den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
        };
        // Coarse sweep of 1/v (disparity is linear in it), then a fine one
        // around the coarse minimum, then a parabola through the fine minimum.
        const int coarse = std::max(5, steps / 3);
        const double dw = (w_max - w_min) / (coarse - 1);
        int best = -1;
        double best_cost = std::numeric_limits<double>::max();
        valid_costs.clear();
        for (int s = 0; s < coarse; ++s) {
            const double c = cost_at(w_min + dw * s);
            if (!std::isfinite(c)) continue;
            valid_costs.push_back(c);
            if (c < best_cost) {
                best_cost = c;
                best = s;
            }
        }
        if (best < 0 || valid_costs.size() < 3) continue;
        std::nth_element(valid_costs.begin(), valid_costs.begin() + valid_costs.size() / 2, valid_costs.end());
        const double median = valid_costs[valid_costs.size() / 2];
        if (best == 0 || best == coarse - 1) {  // at the range edge: the surface is outside the search range
            res.confidence = 0;
            continue;
        }
        constexpr int kFine = 4;  // samples on each side of the coarse minimum
        const double fw = dw / kFine;
        double fine_cost[2 * kFine + 1];
        int fbest = kFine;
        for (int f = -kFine; f <= kFine; ++f) {
            fine_cost[f + kFine] = f == 0 ? best_cost : cost_at(w_min + dw * best + fw * f);
            if (std::isfinite(fine_cost[f + kFine]) && fine_cost[f + kFine] < fine_cost[fbest]) fbest = f + kFine;
        }
        best_cost = fine_cost[fbest];
        double frac = 0;
        if (fbest > 0 && fbest < 2 * kFine && std::isfinite(fine_cost[fbest - 1]) && std::isfinite(fine_cost[fbest + 1])) {
            const double c0 = fine_cost[fbest - 1], c1 = fine_cost[fbest], c2 = fine_cost[fbest + 1];
            const double den = c0 - 2 * c1 + c2;
            if (den > 1e-12) frac = std::clamp(0.5 * (c0 - c2) / den, -0.5, 0.5);
        }
        const double w = w_min + dw * best + fw * (fbest - kFine + frac);
        const double confidence = median > 1e-9 ? std::clamp((median - best_cost) / median, 0.0, 1.0) : 0.0;
        res.confidence = static_cast<float>(confidence);
        res.neighbours_used = static_cast<uint8_t>(std::min(used_max, 255));
        if (confidence < p.min_confidence) continue;
        res.v = static_cast<float>(1.0 / w);
    }
}

}  // namespace


float Vignetting::at(double radius_px) const {
    if (gain.empty()) return 1.0f;
    const size_t k = std::min(gain.size() - 1, static_cast<size_t>(std::max(0.0, radius_px / bin_px)));
    return gain[k];
}

Vignetting estimate_vignetting(const RawView& raw, const MicroLensGrid& grid) {
    Vignetting v;
    const double r = 0.5 * grid.geometry().micro_image_diameter_px;
    const size_t bins = static_cast<size_t>(std::ceil(r / v.bin_px)) + 1;
    std::vector<double> sum(bins, 0.0), count(bins, 0.0);
    for (const Lens& l : grid.lenses()) {
        const int x0 = static_cast<int>(std::floor(l.image_center_px.x() - r)), x1 = static_cast<int>(std::ceil(l.image_center_px.x() + r));
        const int y0 = static_cast<int>(std::floor(l.image_center_px.y() - r)), y1 = static_cast<int>(std::ceil(l.image_center_px.y() + r));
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
    v.gain.resize(bins);
    for (size_t k = 0; k < bins; ++k) v.gain[k] = static_cast<float>(std::max(0.05, peak > 0 ? mean[k] / peak : 1.0));
    const size_t sq_bins = static_cast<size_t>(std::ceil(r * r / v.bin_px2)) + 2;
    v.inverse_sq.resize(sq_bins);
    for (size_t k = 0; k < sq_bins; ++k) v.inverse_sq[k] = 1.0f / v.at(std::sqrt(k * v.bin_px2));
    return v;
}

namespace {
// Median over each lens and its valid first-ring neighbours: neighbouring
// micro-images see nearly the same surface, so this removes most matching
// noise while keeping depth edges (a median does not blur them).
void median_filter(const MicroLensGrid& grid, const MatchParams& p, std::vector<LensDepth>& d) {
    std::vector<float> filtered(d.size(), std::numeric_limits<float>::quiet_NaN());
    std::vector<float> vals;
    std::vector<std::pair<float, float>> near;  // (v, confidence) within smooth_pitches
    for (size_t k = 0; k < d.size(); ++k) {
        if (!std::isfinite(d[k].v)) continue;
        vals.clear();
        near.clear();
        vals.push_back(d[k].v);
        near.emplace_back(d[k].v, d[k].confidence);
        for (const LensNeighbour& nb : grid.lenses()[k].neighbours) {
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
        double sw = 0, sv = 0;
        for (const auto& [v, c] : near) {
            if (std::abs(v - m) > p.smooth_ratio * m) continue;
            const double w = std::max(1e-3f, c);
            sw += w;
            sv += w * v;
        }
        filtered[k] = sw > 0 ? static_cast<float>(sv / sw) : m;
    }
    for (size_t k = 0; k < d.size(); ++k) d[k].v = filtered[k];
}
}  // namespace

std::vector<LensDepth> estimate_virtual_depth(const RawView& raw, const MicroLensGrid& grid, const MatchParams& p,
                                              int threads, const Vignetting* vignetting,
                                              const std::vector<uint8_t>* selected) {
    const Vignetting vig = vignetting ? *vignetting : estimate_vignetting(raw, grid);
    std::vector<LensDepth> out(grid.lenses().size());
    const size_t n = out.size();
    threads = std::max(1, threads);
    if (threads == 1 || n < 64) {
        estimate_range(raw, grid, p, vig, selected, 0, n, out);
        if (p.median_filter) median_filter(grid, p, out);
        return out;
    }
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
        const size_t a = n * t / threads, b = n * (t + 1) / threads;
        pool.emplace_back([&, a, b] { estimate_range(raw, grid, p, vig, selected, a, b, out); });
    }
    for (auto& th : pool) th.join();
    if (p.median_filter) median_filter(grid, p, out);
    return out;
}

}  // namespace nirtrack::depth
