#include "nirtrack/track/tool_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

namespace nirtrack::track {

namespace {
// Best assignment of `ids` to the layout slots by fit RMS (brute force over
// ordered choices; layouts are small).
std::optional<std::vector<int>> best_match(const tool::ToolDefinition& d,
                                           const std::map<uint32_t, Eigen::Vector3d>& pos) {
    std::vector<uint32_t> ids;
    for (const auto& [id, p] : pos) ids.push_back(id);
    const size_t n = d.layout_mm.size();
    if (ids.size() < n || ids.size() > 10) return std::nullopt;
    std::vector<int> chosen(n, -1);
    std::vector<char> used(ids.size(), 0);
    double best = 1e300;
    std::vector<int> best_ids;
    std::vector<Eigen::Vector3d> measured(n);
    // Depth-first over ordered selections.
    std::function<void(size_t)> rec = [&](size_t slot) {
        if (slot == n) {
            for (size_t i = 0; i < n; ++i) measured[i] = pos.at(static_cast<uint32_t>(chosen[i]));
            const geometry::RigidFit f = geometry::fit_rigid(d.layout_mm, measured);
            if (f.valid && f.rms_mm < best) {
                best = f.rms_mm;
                best_ids = chosen;
            }
            return;
        }
        for (size_t k = 0; k < ids.size(); ++k) {
            if (used[k]) continue;
            used[k] = 1;
            chosen[slot] = static_cast<int>(ids[k]);
            rec(slot + 1);
            used[k] = 0;
        }
    };
    rec(0);
    if (best_ids.empty() || best > d.max_fit_rms_mm) return std::nullopt;
    return best_ids;
}
}  // namespace

std::vector<ToolPoseResult> ToolEstimator::update(const std::map<uint32_t, Eigen::Vector3d>& positions) {
    std::vector<ToolPoseResult> out;
    for (tool::ToolDefinition& d : tools_) {
        ToolPoseResult r;
        r.name = d.name;
        r.markers_expected = static_cast<int>(d.layout_mm.size());
        if (d.auto_match && d.marker_ids.empty()) {
            if (auto m = best_match(d, positions)) d.marker_ids = *m;
        }
        std::vector<Eigen::Vector3d> model, measured;
        for (size_t i = 0; i < d.marker_ids.size(); ++i) {
            const auto it = positions.find(static_cast<uint32_t>(d.marker_ids[i]));
            if (it == positions.end()) continue;
            model.push_back(d.layout_mm[i]);
            measured.push_back(it->second);
        }
        r.markers_used = static_cast<int>(model.size());
        if (d.marker_ids.empty()) {
            r.fit.why_invalid = "markers not matched to the layout yet";
        } else {
            r.fit = geometry::fit_rigid(model, measured);
            if (r.fit.valid && r.fit.rms_mm > d.max_fit_rms_mm) {
                r.fit.valid = false;
                r.fit.why_invalid = "fit RMS above max_fit_rms_mm";
            }
        }
        out.push_back(r);
    }
    return out;
}

ToolDepthResult depth_from_tool(const tool::ToolDefinition& tool,
                                const std::map<uint32_t, Eigen::Vector3d>& measured,
                                const std::map<uint32_t, Eigen::Vector3d>& missed_rays,
                                const std::optional<Eigen::Matrix3d>& prior, double max_ray_distance_mm) {
    ToolDepthResult r;
    std::vector<Eigen::Vector3d> model, points;
    std::vector<std::pair<uint32_t, Eigen::Vector3d>> wanted;  // missed id, its layout position
    for (size_t i = 0; i < tool.marker_ids.size() && i < tool.layout_mm.size(); ++i) {
        const auto id = static_cast<uint32_t>(tool.marker_ids[i]);
        if (const auto m = measured.find(id); m != measured.end() && m->second.allFinite()) {
            model.push_back(tool.layout_mm[i]);
            points.push_back(m->second);
        } else if (missed_rays.count(id) != 0) {
            wanted.emplace_back(id, tool.layout_mm[i]);
        }
    }
    r.measured = static_cast<int>(model.size());
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (model.size() >= 3) {
        const geometry::RigidFit fit = geometry::fit_rigid(model, points);
        if (!fit.valid || fit.rms_mm > tool.max_fit_rms_mm) return r;
        R = fit.pose.linear();
        t = fit.pose.translation();
        r.rotation = R;
        r.rms_mm = fit.rms_mm;
    } else if (model.size() == 2 && prior) {
        const Eigen::Vector3d from = *prior * (model[1] - model[0]), to = points[1] - points[0];
        if (from.norm() < 1e-6 || to.norm() < 1e-6) return r;
        R = Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix() * *prior;
        t = 0.5 * (points[0] - R * model[0] + points[1] - R * model[1]);
    } else {
        return r;
    }
    for (const auto& [id, layout] : wanted) {
        const Eigen::Vector3d x = R * layout + t;
        const Eigen::Vector3d& d = missed_rays.at(id);
        const double s = x.dot(d) / d.squaredNorm();  // closest point of the ray: s * d, z = s * d.z()
        if (!(s > 0) || (x - s * d).norm() > max_ray_distance_mm) continue;
        r.z_mm[id] = s * d.z();
    }
    return r;
}

namespace {
// The layout points of a tool's markers seen in `normalized`, with their
// centres and weights (1 / sigma^2: each marker's own sigma if given).
struct SeenMarkers {
    std::vector<uint32_t> ids;
    std::vector<Eigen::Vector3d> model;
    std::vector<Eigen::Vector2d> seen;
    std::vector<double> weight;
};
SeenMarkers seen_markers(const tool::ToolDefinition& tool,
                         const std::map<uint32_t, Eigen::Vector2d>& normalized, double sigma_normalized,
                         const std::map<uint32_t, double>* sigma_each) {
    SeenMarkers m;
    for (size_t i = 0; i < tool.marker_ids.size() && i < tool.layout_mm.size(); ++i) {
        const auto id = static_cast<uint32_t>(tool.marker_ids[i]);
        const auto it = normalized.find(id);
        if (it == normalized.end() || !it->second.allFinite()) continue;
        m.ids.push_back(id);
        m.model.push_back(tool.layout_mm[i]);
        m.seen.push_back(it->second);
        double s = sigma_normalized;
        if (sigma_each != nullptr) {
            if (const auto e = sigma_each->find(id); e != sigma_each->end() && e->second > 0) s = e->second;
        }
        m.weight.push_back(1.0 / (s * s));
    }
    return m;
}
}  // namespace

ToolPnP pnp_tool(const tool::ToolDefinition& tool, const std::map<uint32_t, Eigen::Vector2d>& normalized,
                 const Eigen::Isometry3d& initial, double sigma_normalized, int min_markers,
                 const std::map<uint32_t, double>* sigma_each) {
    ToolPnP r;
    const SeenMarkers found = seen_markers(tool, normalized, sigma_normalized, sigma_each);
    const std::vector<uint32_t>& ids = found.ids;
    const std::vector<Eigen::Vector3d>& model = found.model;
    const std::vector<Eigen::Vector2d>& seen = found.seen;
    const std::vector<double>& weight = found.weight;
    r.markers = static_cast<int>(ids.size());
    if (r.markers < std::max(3, min_markers)) {
        r.why_invalid = "too few markers seen";
        return r;
    }
    Eigen::Matrix3d R = initial.linear();
    Eigen::Vector3d t = initial.translation();
    const auto skew = [](const Eigen::Vector3d& v) {
        Eigen::Matrix3d m;
        m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
        return m;
    };
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    Mat6 JtJ;
    Vec6 Jtr;
    double sq = 0;
    // The weighted normal equations and the squared residual at (R, t); false
    // if a marker is behind the camera. Rotation parameters: R <- exp(w) R.
    const auto linearise = [&] {
        JtJ.setZero();
        Jtr.setZero();
        sq = 0;
        for (size_t i = 0; i < model.size(); ++i) {
            const Eigen::Vector3d RX = R * model[i], X = RX + t;
            if (!(X.z() > 1e-6)) return false;
            const double iz = 1.0 / X.z();
            const Eigen::Vector2d res(X.x() * iz - seen[i].x(), X.y() * iz - seen[i].y());
            Eigen::Matrix<double, 2, 3> dproj;
            dproj << iz, 0, -X.x() * iz * iz, 0, iz, -X.y() * iz * iz;
            Eigen::Matrix<double, 2, 6> J;
            J.leftCols<3>() = -dproj * skew(RX);
            J.rightCols<3>() = dproj;
            JtJ += weight[i] * J.transpose() * J;
            Jtr += weight[i] * J.transpose() * res;
            sq += res.squaredNorm();
        }
        return true;
    };
    const auto damped = [&] { return Mat6(JtJ + 1e-12 * JtJ.trace() * Mat6::Identity()); };
    for (int iter = 0; iter < 20; ++iter) {
        if (!linearise()) {
            r.why_invalid = "a marker behind the camera";
            return r;
        }
        const Vec6 step = -damped().ldlt().solve(Jtr);
        if (!step.allFinite()) {
            r.why_invalid = "no solution";
            return r;
        }
        const Eigen::Vector3d w = step.head<3>();
        if (w.norm() > 1e-12) R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * R;
        t += step.tail<3>();
        if (w.norm() < 1e-10 && step.tail<3>().norm() < 1e-7) break;
    }
    // Residual and covariance at the solution.
    if (!linearise()) {
        r.why_invalid = "a marker behind the camera";
        return r;
    }
    const Mat6 cov = damped().inverse();
    r.rms = std::sqrt(sq / static_cast<double>(model.size()));
    r.pose.linear() = R;
    r.pose.translation() = t;
    for (size_t i = 0; i < model.size(); ++i) {
        const Eigen::Vector3d RX = R * model[i];
        Eigen::Matrix<double, 1, 6> dz;  // of the marker's z by the pose parameters
        dz.leftCols<3>() = -skew(RX).row(2);
        dz.rightCols<3>() = Eigen::RowVector3d(0, 0, 1);
        r.z_mm[ids[i]] = (RX + t).z();
        r.z_sigma_mm[ids[i]] = std::sqrt(std::max(0.0, (dz * cov * dz.transpose())(0, 0)));
    }
    r.valid = std::isfinite(r.rms);
    if (!r.valid) r.why_invalid = "no solution";
    return r;
}

ToolPnP pnp_tool_translation(const tool::ToolDefinition& tool,
                             const std::map<uint32_t, Eigen::Vector2d>& normalized,
                             const Eigen::Isometry3d& initial, double sigma_normalized,
                             double rotation_sigma_rad, const std::map<uint32_t, double>* sigma_each) {
    ToolPnP r;
    const SeenMarkers found = seen_markers(tool, normalized, sigma_normalized, sigma_each);
    const std::vector<uint32_t>& ids = found.ids;
    const std::vector<Eigen::Vector2d>& seen = found.seen;
    const std::vector<double>& weight = found.weight;
    const Eigen::Matrix3d R = initial.linear();
    std::vector<Eigen::Vector3d> rotated;  // R * layout
    for (const Eigen::Vector3d& x : found.model) rotated.push_back(R * x);
    r.markers = static_cast<int>(ids.size());
    if (r.markers < 2) {
        r.why_invalid = "too few markers seen";
        return r;
    }
    Eigen::Vector3d t = initial.translation();
    Eigen::Matrix3d JtJ;
    Eigen::Vector3d Jtr;
    double sq = 0;
    const auto linearise = [&] {
        JtJ.setZero();
        Jtr.setZero();
        sq = 0;
        for (size_t i = 0; i < rotated.size(); ++i) {
            const Eigen::Vector3d X = rotated[i] + t;
            if (!(X.z() > 1e-6)) return false;
            const double iz = 1.0 / X.z();
            const Eigen::Vector2d res(X.x() * iz - seen[i].x(), X.y() * iz - seen[i].y());
            Eigen::Matrix<double, 2, 3> J;
            J << iz, 0, -X.x() * iz * iz, 0, iz, -X.y() * iz * iz;
            JtJ += weight[i] * J.transpose() * J;
            Jtr += weight[i] * J.transpose() * res;
            sq += res.squaredNorm();
        }
        return true;
    };
    const auto damped = [&] {
        return Eigen::Matrix3d(JtJ + 1e-12 * JtJ.trace() * Eigen::Matrix3d::Identity());
    };
    for (int iter = 0; iter < 20; ++iter) {
        if (!linearise()) {
            r.why_invalid = "a marker behind the camera";
            return r;
        }
        const Eigen::Vector3d step = -damped().ldlt().solve(Jtr);
        if (!step.allFinite()) {
            r.why_invalid = "no solution";
            return r;
        }
        t += step;
        if (step.norm() < 1e-7) break;
    }
    if (!linearise()) {
        r.why_invalid = "a marker behind the camera";
        return r;
    }
    const Eigen::Matrix3d cov = damped().inverse();
    r.rms = std::sqrt(sq / static_cast<double>(rotated.size()));
    r.pose.linear() = R;
    r.pose.translation() = t;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& x : rotated) centre += x;
    centre /= static_cast<double>(rotated.size());
    for (size_t i = 0; i < rotated.size(); ++i) {
        const double lever = (rotated[i] - centre).norm();
        const double rot = lever * rotation_sigma_rad;
        r.z_mm[ids[i]] = (rotated[i] + t).z();
        r.z_sigma_mm[ids[i]] = std::sqrt(std::max(0.0, cov(2, 2)) + rot * rot);
    }
    r.valid = std::isfinite(r.rms);
    if (!r.valid) r.why_invalid = "no solution";
    return r;
}

void ToolEstimator::forget_matches() {
    for (tool::ToolDefinition& d : tools_) {
        if (d.auto_match) d.marker_ids.clear();
    }
}

}  // namespace nirtrack::track
