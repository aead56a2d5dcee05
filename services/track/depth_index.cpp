#include "depth_index.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::track {

void DepthIndex::build(const DepthGrid& g, const Eigen::Isometry3d& nir_T_plenoptic, const NirPinhole& nir,
                       double cell_px, float min_confidence) {
    stats_ = {};
    cell_ = std::max(1.0, cell_px);
    cells_x_ = static_cast<int>(std::ceil(nir.width / cell_)) + 1;
    cells_y_ = static_cast<int>(std::ceil(nir.height / cell_)) + 1;
    const size_t cells = static_cast<size_t>(cells_x_) * cells_y_;
    start_.assign(cells + 1, 0);
    pu_.clear();
    pv_.clear();
    pz_.clear();
    cell_of_.clear();
    if (!g.depth_mm || g.width <= 0 || g.height <= 0 || g.fx <= 0 || g.fy <= 0) return;

    const Eigen::Matrix3f R = nir_T_plenoptic.linear().cast<float>();
    const Eigen::Vector3f t = nir_T_plenoptic.translation().cast<float>();
    const float ifx = static_cast<float>(1.0 / g.fx), ify = static_cast<float>(1.0 / g.fy);
    const float gcx = static_cast<float>(g.cx), gcy = static_cast<float>(g.cy);
    const float nfx = static_cast<float>(nir.fx), nfy = static_cast<float>(nir.fy);
    const float ncx = static_cast<float>(nir.cx), ncy = static_cast<float>(nir.cy);
    const float inv_cell = static_cast<float>(1.0 / cell_);
    const float umax = static_cast<float>(nir.width), vmax = static_cast<float>(nir.height);
    for (int y = 0; y < g.height; ++y) {
        const float* row = g.depth_mm + static_cast<size_t>(y) * g.width;
        const float* conf = g.confidence ? g.confidence + static_cast<size_t>(y) * g.width : nullptr;
        const float ry = (static_cast<float>(y) - gcy) * ify;
        for (int x = 0; x < g.width; ++x) {
            const float z = row[x];
            if (!(z > 0.0f) || !std::isfinite(z)) continue;  // NaN, inf and non-positive never used
            ++stats_.points_in;
            if (conf && !(conf[x] >= min_confidence)) {
                ++stats_.rejected_confidence;
                continue;
            }
            const float rx = (static_cast<float>(x) - gcx) * ifx;
            const Eigen::Vector3f p = R * Eigen::Vector3f(rx * z, ry * z, z) + t;
            if (p.z() <= 0.0f) continue;
            const float iz = 1.0f / p.z();
            const float u = nfx * p.x() * iz + ncx, v = nfy * p.y() * iz + ncy;
            if (!(u >= 0.0f && v >= 0.0f && u < umax && v < vmax)) continue;
            const uint32_t c = static_cast<uint32_t>(static_cast<int>(v * inv_cell) * cells_x_ + static_cast<int>(u * inv_cell));
            cell_of_.push_back(c);
            pu_.push_back(u);
            pv_.push_back(v);
            pz_.push_back(p.z());
        }
    }
    const size_t n = cell_of_.size();
    stats_.points_indexed = static_cast<int64_t>(n);
    for (uint32_t c : cell_of_) ++start_[c + 1];
    for (size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    u_.resize(n);
    v_.resize(n);
    z_.resize(n);
    std::vector<uint32_t> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < n; ++i) {
        const uint32_t k = fill[cell_of_[i]]++;
        u_[k] = pu_[i];
        v_[k] = pv_[i];
        z_[k] = pz_[i];
    }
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
            for (uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
                const float du = u_[k] - static_cast<float>(u), dv = v_[k] - static_cast<float>(v);
                if (du * du + dv * dv <= r2) scratch_.push_back(z_[k]);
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

}  // namespace nirtrack::track
