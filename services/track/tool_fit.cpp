#include "tool_fit.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

namespace nirtrack::track {

RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& measured) {
    RigidFit fit;
    const size_t n = std::min(model.size(), measured.size());
    fit.points = static_cast<int>(n);
    if (n < 3) {
        fit.why_invalid = "fewer than 3 markers";
        return fit;
    }
    Eigen::Matrix3Xd a(3, n), b(3, n);
    for (size_t i = 0; i < n; ++i) {
        if (!measured[i].allFinite() || !model[i].allFinite()) {
            fit.why_invalid = "non-finite marker position";
            return fit;
        }
        a.col(static_cast<Eigen::Index>(i)) = model[i];
        b.col(static_cast<Eigen::Index>(i)) = measured[i];
    }
    const Eigen::Vector3d ca = a.rowwise().mean(), cb = b.rowwise().mean();
    const Eigen::Matrix3Xd da = a.colwise() - ca, db = b.colwise() - cb;
    // Collinear (or coincident) model points leave the rotation about their line free.
    const Eigen::JacobiSVD<Eigen::Matrix3Xd> shape(da);
    if (shape.singularValues()(1) < 1e-6 * std::max(1.0, shape.singularValues()(0))) {
        fit.why_invalid = "markers are collinear";
        return fit;
    }
    const Eigen::Matrix3d cov = db * da.transpose();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;  // no reflections
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    fit.pose.linear() = R;
    fit.pose.translation() = cb - R * ca;
    double sq = 0;
    for (size_t i = 0; i < n; ++i) sq += (fit.pose * model[i] - measured[i]).squaredNorm();
    fit.rms_mm = std::sqrt(sq / static_cast<double>(n));
    fit.valid = true;
    return fit;
}

Result<std::vector<ToolDefinition>> load_tool_definitions(const std::string& path) {
    using R = Result<std::vector<ToolDefinition>>;
    YAML::Node root;
    try {
        root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
        return R(Status::error(path + ": " + e.what()));
    }
    if (!root["tools"] || !root["tools"].IsSequence()) return R(Status::error(path + ": needs a 'tools:' list"));
    std::vector<ToolDefinition> tools;
    int index = 0;
    for (const YAML::Node& t : root["tools"]) {
        const std::string where = path + ": tools[" + std::to_string(index++) + "]";
        try {
            ToolDefinition d;
            if (!t["name"]) return R(Status::error(where + ": missing 'name'"));
            d.name = t["name"].as<std::string>();
            if (d.name.empty() || d.name.size() > 58) return R(Status::error(where + ": name must be 1..58 characters"));
            if (t["max_fit_rms_mm"]) d.max_fit_rms_mm = t["max_fit_rms_mm"].as<double>();
            if (!(d.max_fit_rms_mm > 0)) return R(Status::error(where + " (" + d.name + "): max_fit_rms_mm must be > 0"));
            d.auto_match = t["match"] && t["match"].as<std::string>() == "auto";
            if (t["match"] && !d.auto_match && t["match"].as<std::string>() != "ids") {
                return R(Status::error(where + " (" + d.name + "): match must be 'ids' or 'auto'"));
            }
            if (!t["markers"] || !t["markers"].IsSequence()) return R(Status::error(where + " (" + d.name + "): needs a 'markers:' list"));
            int k = 0;
            for (const YAML::Node& m : t["markers"]) {
                const std::string mw = where + " (" + d.name + ") markers[" + std::to_string(k++) + "]";
                const YAML::Node p = m["position_mm"];
                if (!p || !p.IsSequence() || p.size() != 3) return R(Status::error(mw + ": position_mm must be [x, y, z]"));
                const Eigen::Vector3d v(p[0].as<double>(), p[1].as<double>(), p[2].as<double>());
                if (!v.allFinite()) return R(Status::error(mw + ": position_mm is not finite"));
                if (!d.auto_match) {
                    if (!m["id"]) return R(Status::error(mw + ": missing 'id' (or set match: auto)"));
                    const int id = m["id"].as<int>();
                    if (id < 0) return R(Status::error(mw + ": id must be >= 0"));
                    if (std::find(d.marker_ids.begin(), d.marker_ids.end(), id) != d.marker_ids.end()) {
                        return R(Status::error(mw + ": id " + std::to_string(id) + " used twice"));
                    }
                    d.marker_ids.push_back(id);
                }
                d.layout_mm.push_back(v);
            }
            if (d.layout_mm.size() < 3) return R(Status::error(where + " (" + d.name + "): a tool needs >= 3 markers"));
            if (d.auto_match && d.layout_mm.size() > 8) {
                return R(Status::error(where + " (" + d.name + "): match: auto supports up to 8 markers; give ids"));
            }
            if (!fit_rigid(d.layout_mm, d.layout_mm).valid) return R(Status::error(where + " (" + d.name + "): layout is collinear"));
            tools.push_back(std::move(d));
        } catch (const YAML::Exception& e) {
            return R(Status::error(where + ": " + e.what()));
        }
    }
    return R(std::move(tools));
}

namespace {
// Best assignment of `ids` to the layout slots by fit RMS (brute force over
// ordered choices; layouts are small).
std::optional<std::vector<int>> best_match(const ToolDefinition& d, const std::map<uint32_t, Eigen::Vector3d>& pos) {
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
            const RigidFit f = fit_rigid(d.layout_mm, measured);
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
    for (ToolDefinition& d : tools_) {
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
            r.fit = fit_rigid(model, measured);
            if (r.fit.valid && r.fit.rms_mm > d.max_fit_rms_mm) {
                r.fit.valid = false;
                r.fit.why_invalid = "fit RMS above max_fit_rms_mm";
            }
        }
        out.push_back(r);
    }
    return out;
}

void ToolEstimator::forget_matches() {
    for (ToolDefinition& d : tools_) {
        if (d.auto_match) d.marker_ids.clear();
    }
}

}  // namespace nirtrack::track
