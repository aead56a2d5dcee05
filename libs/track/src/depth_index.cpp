#include "nirtrack/track/depth_index.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace nirtrack::track {

void DepthIndex::build(const DepthGrid& g, const Eigen::Isometry3d& nir_T_plenoptic, const NirPinhole& nir,
                       double cell_px, float min_confidence, const std::vector<Roi>* rois, int step) {
    step = std::max(1, step);
    stats_ = {};
    cell_ = std::max(1.0, cell_px);
    cells_x_ = static_cast<int>(std::ceil(nir.width / cell_)) + 1;
    cells_y_ = static_cast<int>(std::ceil(nir.height / cell_)) + 1;
    const size_t cells = static_cast<size_t>(cells_x_) * cells_y_;
    head_.assign(cells, -1);
    if (!g.depth_mm || g.width <= 0 || g.height <= 0 || g.fx <= 0 || g.fy <= 0) return;

    // p_nir = R (z (rx, ry, 1)) + t = z (rx R0 + ry R1 + R2) + t: per-column
    // and per-row terms are precomputed, so a point costs a few multiply-adds
    // and one division; no allocation in the loop.
    const Eigen::Matrix3f R = nir_T_plenoptic.linear().cast<float>();
    const Eigen::Vector3f t = nir_T_plenoptic.translation().cast<float>();
    col_.resize(static_cast<size_t>(g.width) * 3);
    for (int x = 0; x < g.width; ++x) {
        const float rx = static_cast<float>((x - g.cx) / g.fx);
        for (int k = 0; k < 3; ++k) col_[static_cast<size_t>(x) * 3 + k] = rx * R(k, 0);
    }
    const float nfx = static_cast<float>(nir.fx), nfy = static_cast<float>(nir.fy);
    const float ncx = static_cast<float>(nir.cx), ncy = static_cast<float>(nir.cy);
    const float inv_cell = static_cast<float>(1.0 / cell_);
    const float umax = static_cast<float>(nir.width), vmax = static_cast<float>(nir.height);
    const size_t capacity = static_cast<size_t>(g.width) * g.height;
    if (next_.size() < capacity) {
        next_.resize(capacity);
        pu_.resize(capacity);
        pv_.resize(capacity);
        pz_.resize(capacity);
    }
    size_t n = 0;
    int64_t points_in = 0, rejected_confidence = 0;
    const uint32_t cx_count = static_cast<uint32_t>(cells_x_);
    // Spans [x0, x1) per row to visit: the whole row, or the marked tiles.
    constexpr int kTile = 16;
    const int tiles_x = (g.width + kTile - 1) / kTile, tiles_y = (g.height + kTile - 1) / kTile;
    if (rois) {
        tiles_.assign(static_cast<size_t>(tiles_x) * tiles_y, 0);
        for (const Roi& r : *rois) {
            const int tx0 = std::max(0, r.x0 / kTile), tx1 = std::min(tiles_x - 1, (r.x1 - 1) / kTile);
            const int ty0 = std::max(0, r.y0 / kTile), ty1 = std::min(tiles_y - 1, (r.y1 - 1) / kTile);
            if (r.x1 <= 0 || r.y1 <= 0 || r.x0 >= g.width || r.y0 >= g.height) continue;
            for (int ty = ty0; ty <= ty1; ++ty) {
                for (int tx = tx0; tx <= tx1; ++tx) tiles_[static_cast<size_t>(ty) * tiles_x + tx] = 1;
            }
        }
    }
    int64_t visited = 0;
    // Raw pointers: stores through vector members would make the compiler
    // reload every member pointer after each store (aliasing).
    float* const out_u = pu_.data();
    float* const out_v = pv_.data();
    float* const out_z = pz_.data();
    int32_t* const heads = head_.data();
    int32_t* const nexts = next_.data();
    const float* const cols = col_.data();
    const float tx_ = t.x(), ty_ = t.y(), tz_ = t.z();
    for (int y = 0; y < g.height; y += step) {
        const float* row = g.depth_mm + static_cast<size_t>(y) * g.width;
        const float* conf = g.confidence ? g.confidence + static_cast<size_t>(y) * g.width : nullptr;
        const float ry = static_cast<float>((y - g.cy) / g.fy);
        const float a0 = ry * R(0, 1) + R(0, 2), a1 = ry * R(1, 1) + R(1, 2), a2 = ry * R(2, 1) + R(2, 2);
        const uint8_t* tile_row = rois ? tiles_.data() + static_cast<size_t>(y / kTile) * tiles_x : nullptr;
        for (int tx = 0; tx < (rois ? tiles_x : 1); ++tx) {
            if (tile_row && !tile_row[tx]) continue;
            int x_begin = rois ? tx * kTile : 0;
            x_begin = (x_begin + step - 1) / step * step;  // on the step grid
            const int x_end = rois ? std::min(g.width, tx * kTile + kTile) : g.width;
            visited += (x_end - x_begin + step - 1) / step;
            const float* c = cols + static_cast<size_t>(x_begin) * 3;
            for (int x = x_begin; x < x_end; x += step, c += 3 * step) {
                const float z = row[x];
                if (!(z > 0.0f && z < 1e30f)) continue;  // NaN, inf and non-positive never used
                ++points_in;
                if (conf && !(conf[x] >= min_confidence)) {
                    ++rejected_confidence;
                    continue;
                }
                const float pz = z * (c[2] + a2) + tz_;
                if (!(pz > 0.0f)) continue;
                const float iz = 1.0f / pz;
                const float u = nfx * (z * (c[0] + a0) + tx_) * iz + ncx;
                const float v = nfy * (z * (c[1] + a1) + ty_) * iz + ncy;
                if (!(u >= 0.0f && v >= 0.0f && u < umax && v < vmax)) continue;
                const uint32_t cell =
                    static_cast<uint32_t>(v * inv_cell) * cx_count + static_cast<uint32_t>(u * inv_cell);
                // Push onto the cell's list: sequential writes, the list heads
                // (one per 5 px cell) stay in cache.
                nexts[n] = heads[cell];
                heads[cell] = static_cast<int32_t>(n);
                out_u[n] = u;
                out_v[n] = v;
                out_z[n] = pz;
                ++n;
            }
        }
    }
    stats_.pixels_visited = visited;
    stats_.points_in = points_in;
    stats_.rejected_confidence = rejected_confidence;
    stats_.points_indexed = static_cast<int64_t>(n);
}

DepthQuery DepthIndex::query(double u, double v, double radius_px, int min_points) const {
    DepthQuery q;
    if (stats_.points_indexed == 0 || !std::isfinite(u) || !std::isfinite(v)) return q;
    const int span = static_cast<int>(std::ceil(radius_px / cell_));
    const int cx = static_cast<int>(std::floor(u / cell_)), cy = static_cast<int>(std::floor(v / cell_));
    const float r2 = static_cast<float>(radius_px * radius_px);
    scratch_.clear();
    for (int y = std::max(0, cy - span); y <= std::min(cells_y_ - 1, cy + span); ++y) {
        for (int x = std::max(0, cx - span); x <= std::min(cells_x_ - 1, cx + span); ++x) {
            const size_t c = static_cast<size_t>(y) * cells_x_ + x;
            for (int32_t k = head_[c]; k >= 0; k = next_[k]) {
                const float du = pu_[k] - static_cast<float>(u), dv = pv_[k] - static_cast<float>(v);
                if (du * du + dv * dv <= r2) scratch_.push_back(pz_[k]);
            }
        }
    }
    q.points = static_cast<int>(scratch_.size());
    if (q.points < std::max(1, min_points)) return q;
    const auto mid = scratch_.begin() + scratch_.size() / 2;
    std::nth_element(scratch_.begin(), mid, scratch_.end());
    q.z_mm = *mid;
    for (float& z : scratch_) z = std::abs(z - q.z_mm);
    std::nth_element(scratch_.begin(), mid, scratch_.end());
    q.spread_mm = *mid;
    q.valid = true;
    return q;
}

DepthQuery DepthIndex::query_ring(double u, double v, double inner_px, double outer_px,
                                  int min_points) const {
    DepthQuery q;
    if (stats_.points_indexed == 0 || !std::isfinite(u) || !std::isfinite(v) || !(outer_px > inner_px))
        return q;
    const int span = static_cast<int>(std::ceil(outer_px / cell_));
    const int cx = static_cast<int>(std::floor(u / cell_)), cy = static_cast<int>(std::floor(v / cell_));
    const float r_in2 = static_cast<float>(inner_px * inner_px),
                r_out2 = static_cast<float>(outer_px * outer_px);
    scratch_.clear();
    ring_u_.clear();
    ring_v_.clear();
    int quadrants = 0;
    for (int y = std::max(0, cy - span); y <= std::min(cells_y_ - 1, cy + span); ++y) {
        for (int x = std::max(0, cx - span); x <= std::min(cells_x_ - 1, cx + span); ++x) {
            const size_t c = static_cast<size_t>(y) * cells_x_ + x;
            for (int32_t k = head_[c]; k >= 0; k = next_[k]) {
                const float du = pu_[k] - static_cast<float>(u), dv = pv_[k] - static_cast<float>(v);
                const float d2 = du * du + dv * dv;
                if (d2 < r_in2 || d2 > r_out2) continue;
                scratch_.push_back(pz_[k]);
                ring_u_.push_back(du);
                ring_v_.push_back(dv);
                if (std::abs(du) > 0.5f && std::abs(dv) > 0.5f)
                    quadrants |= 1 << ((du > 0 ? 1 : 0) + (dv > 0 ? 2 : 0));
            }
        }
    }
    const size_t n = scratch_.size();
    q.points = static_cast<int>(n);
    if (q.points < std::max(3, min_points) || __builtin_popcount(static_cast<unsigned>(quadrants)) < 3)
        return q;
    // Scale the offsets to the ring so the normal equations stay well conditioned.
    const double scale = 1.0 / outer_px;
    const auto fit = [&](const std::vector<uint8_t>& use, Eigen::Vector3d& plane) {
        Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
        Eigen::Vector3d b = Eigen::Vector3d::Zero();
        int used = 0;
        for (size_t k = 0; k < n; ++k) {
            if (!use[k]) continue;
            const Eigen::Vector3d a(1.0, ring_u_[k] * scale, ring_v_[k] * scale);
            A += a * a.transpose();
            b += a * static_cast<double>(scratch_[k]);
            ++used;
        }
        if (used < 3) return false;
        const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
        if (ldlt.info() != Eigen::Success || ldlt.rcond() < 1e-6) return false;
        plane = ldlt.solve(b);
        return plane.allFinite();
    };
    std::vector<uint8_t> use(n, 1);
    Eigen::Vector3d plane;
    if (!fit(use, plane)) return q;
    // Every point's residual to the plane; returns the median over the points in use.
    std::vector<float> residual(n), in_use;
    const auto median_residual = [&] {
        in_use.clear();
        for (size_t k = 0; k < n; ++k) {
            residual[k] = std::abs(scratch_[k] - static_cast<float>(plane(0) + plane(1) * ring_u_[k] * scale +
                                                                    plane(2) * ring_v_[k] * scale));
            if (use[k]) in_use.push_back(residual[k]);
        }
        const auto mid = in_use.begin() + in_use.size() / 2;
        std::nth_element(in_use.begin(), mid, in_use.end());
        return *mid;
    };
    const float mad = median_residual();
    const float limit = std::max(3.0f * mad, 0.3f);
    int kept = 0, kept_quadrants = 0;
    for (size_t k = 0; k < n; ++k) {
        use[k] = residual[k] <= limit ? 1 : 0;
        kept += use[k];
        if (use[k] && std::abs(ring_u_[k]) > 0.5f && std::abs(ring_v_[k]) > 0.5f) {
            kept_quadrants |= 1 << ((ring_u_[k] > 0 ? 1 : 0) + (ring_v_[k] > 0 ? 2 : 0));
        }
    }
    if (kept < std::max(3, min_points) || __builtin_popcount(static_cast<unsigned>(kept_quadrants)) < 3 ||
        !fit(use, plane)) {
        return q;
    }
    q.z_mm = static_cast<float>(plane(0));
    q.spread_mm = median_residual();  // of the points kept
    q.points = kept;
    q.valid = std::isfinite(q.z_mm);
    return q;
}

}  // namespace nirtrack::track
