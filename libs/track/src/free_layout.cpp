#include "nirtrack/track/free_layout.h"

#include <cmath>
#include <vector>

#include "nirtrack/geometry/rigid_fit.h"

namespace nirtrack::track {

FreeLayoutUpdate FreeLayout::add_snapshot(int64_t stamp_ns,
                                          const std::map<uint32_t, Eigen::Vector3d>& points) {
    std::map<uint32_t, Eigen::Vector3d> seen;
    for (const auto& [id, p] : points) {
        if (p.allFinite()) seen[id] = p;
    }
    if (static_cast<int>(seen.size()) < params_.min_markers) return FreeLayoutUpdate::kTooFew;
    std::vector<uint32_t> common;
    for (const auto& [id, p] : seen) {
        if (points_.count(id)) common.push_back(id);
    }
    if (static_cast<int>(common.size()) < params_.min_markers) {
        // Too few of the layout's points to fit: a layout that has them keeps waiting; a new one starts.
        if (static_cast<int>(points_.size()) >= params_.min_markers) return FreeLayoutUpdate::kTooFew;
        Eigen::Vector3d c(0, 0, 0);
        for (const auto& [id, p] : seen) c += p;
        c /= static_cast<double>(seen.size());
        points_.clear();
        for (const auto& [id, p] : seen) points_[id] = Point{p - c, 1, stamp_ns, 0};
        last_fit_rms_mm_ = 0;
        return FreeLayoutUpdate::kStarted;
    }
    // Drop the worst point while it is an outlier and enough remain: each point judged by the fit of
    // the others (in a fit of all, one point off by d leaves it well under d: the others take a share).
    const auto fit_of = [&](const std::vector<uint32_t>& ids) {
        std::vector<Eigen::Vector3d> model, measured;
        for (const uint32_t id : ids) {
            model.push_back(points_.at(id).p);
            measured.push_back(seen.at(id));
        }
        return geometry::fit_rigid(model, measured);
    };
    std::vector<uint32_t> inliers = common;
    while (static_cast<int>(inliers.size()) > params_.min_markers) {
        size_t worst = 0;
        double worst_mm = -1;
        for (size_t i = 0; i < inliers.size(); ++i) {
            std::vector<uint32_t> others = inliers;
            others.erase(others.begin() + static_cast<std::ptrdiff_t>(i));
            const geometry::RigidFit f = fit_of(others);
            if (!f.valid) continue;
            const double r = (f.pose * points_.at(inliers[i]).p - seen.at(inliers[i])).norm();
            if (r > worst_mm) worst_mm = r, worst = i;
        }
        if (worst_mm <= params_.outlier_mm) break;
        inliers.erase(inliers.begin() + static_cast<std::ptrdiff_t>(worst));
    }
    const geometry::RigidFit fit = fit_of(inliers);
    if (!fit.valid) return FreeLayoutUpdate::kTooFew;
    if (fit.rms_mm > params_.max_fit_rms_mm) return FreeLayoutUpdate::kRejected;
    last_fit_rms_mm_ = fit.rms_mm;
    const Eigen::Isometry3d layout_T_nir = fit.pose.inverse();
    for (const auto& [id, p] : seen) {
        const Eigen::Vector3d q = layout_T_nir * p;
        auto it = points_.find(id);
        if (it == points_.end()) {  // a marker new to the layout
            points_[id] = Point{q, 1, stamp_ns, 0};
            continue;
        }
        Point& pt = it->second;
        if ((q - pt.p).norm() > params_.outlier_mm) {
            ++outliers_;
            if (++pt.outlier_streak >= params_.restart_after) pt = Point{q, 1, stamp_ns, 0};
            continue;
        }
        pt.outlier_streak = 0;
        // The mean of its samples until the window is tau long, then an exponential average over tau.
        const double dt = std::abs(static_cast<double>(stamp_ns - pt.stamp_ns)) * 1e-9;
        const double fading = params_.tau_s > 0 ? 1.0 - std::exp(-dt / params_.tau_s) : 1.0;
        const double a = std::max(1.0 / static_cast<double>(pt.samples + 1), fading);
        pt.p += a * (q - pt.p);
        ++pt.samples;
        pt.stamp_ns = std::max(pt.stamp_ns, stamp_ns);
    }
    return FreeLayoutUpdate::kUpdated;
}

void FreeLayout::retain(const std::set<uint32_t>& alive) {
    for (auto it = points_.begin(); it != points_.end();) {
        it = alive.count(it->first) ? std::next(it) : points_.erase(it);
    }
}

bool FreeLayout::contains(uint32_t id) const {
    const auto it = points_.find(id);
    return it != points_.end() && it->second.samples >= static_cast<uint64_t>(params_.min_samples);
}

std::optional<tool::ToolDefinition> FreeLayout::as_tool(const std::string& name) const {
    tool::ToolDefinition t;
    t.name = name;
    t.max_fit_rms_mm = params_.max_fit_rms_mm;
    for (const auto& [id, pt] : points_) {
        if (pt.samples < static_cast<uint64_t>(params_.min_samples)) continue;
        t.marker_ids.push_back(static_cast<int>(id));
        t.layout_mm.push_back(pt.p);
    }
    if (t.marker_ids.size() < 3) return std::nullopt;
    return t;
}

}  // namespace nirtrack::track
