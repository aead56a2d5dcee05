#include "nirtrack/tool/tool_definition.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>

#include "nirtrack/geometry/rigid_fit.h"

namespace nirtrack::tool {

double relative_layout_tolerance(const ToolDefinition& tool) {
    if (tool.layout_mm.empty() || tool.layout_tolerance_mm <= 0) return 0.0;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : tool.layout_mm) c += p;
    c /= static_cast<double>(tool.layout_mm.size());
    double sq = 0;
    for (const Eigen::Vector3d& p : tool.layout_mm) sq += (p - c).squaredNorm();
    const double size = std::sqrt(sq / static_cast<double>(tool.layout_mm.size()));
    return size > 0 ? tool.layout_tolerance_mm / size : 0.0;
}

Result<std::vector<ToolDefinition>> load_tool_definitions(const std::string& path) {
    using R = Result<std::vector<ToolDefinition>>;
    YAML::Node root;
    try {
        root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
        return R(Status::error(path + ": " + e.what()));
    }
    if (!root["tools"] || !root["tools"].IsSequence())
        return R(Status::error(path + ": needs a 'tools:' list"));
    std::vector<ToolDefinition> tools;
    int index = 0;
    for (const YAML::Node& t : root["tools"]) {
        const std::string where = path + ": tools[" + std::to_string(index++) + "]";
        try {
            ToolDefinition d;
            if (!t["name"]) return R(Status::error(where + ": missing 'name'"));
            d.name = t["name"].as<std::string>();
            if (d.name.empty() || d.name.size() > 58)
                return R(Status::error(where + ": name must be 1..58 characters"));
            if (t["max_fit_rms_mm"]) d.max_fit_rms_mm = t["max_fit_rms_mm"].as<double>();
            if (t["layout_tolerance_mm"]) d.layout_tolerance_mm = t["layout_tolerance_mm"].as<double>();
            if (!(d.layout_tolerance_mm >= 0 && d.layout_tolerance_mm < 100))
                return R(Status::error(where + " (" + d.name + "): layout_tolerance_mm must be in [0, 100)"));
            if (!(d.max_fit_rms_mm > 0))
                return R(Status::error(where + " (" + d.name + "): max_fit_rms_mm must be > 0"));
            d.auto_match = t["match"] && t["match"].as<std::string>() == "auto";
            if (t["match"] && !d.auto_match && t["match"].as<std::string>() != "ids") {
                return R(Status::error(where + " (" + d.name + "): match must be 'ids' or 'auto'"));
            }
            if (!t["markers"] || !t["markers"].IsSequence())
                return R(Status::error(where + " (" + d.name + "): needs a 'markers:' list"));
            int k = 0;
            for (const YAML::Node& m : t["markers"]) {
                const std::string mw = where + " (" + d.name + ") markers[" + std::to_string(k++) + "]";
                const YAML::Node p = m["position_mm"];
                if (!p || !p.IsSequence() || p.size() != 3)
                    return R(Status::error(mw + ": position_mm must be [x, y, z]"));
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
            if (d.layout_mm.size() < 3)
                return R(Status::error(where + " (" + d.name + "): a tool needs >= 3 markers"));
            if (d.auto_match && d.layout_mm.size() > 8) {
                return R(Status::error(where + " (" + d.name +
                                       "): match: auto supports up to 8 markers; give ids"));
            }
            if (!geometry::fit_rigid(d.layout_mm, d.layout_mm).valid)
                return R(Status::error(where + " (" + d.name + "): layout is collinear"));
            tools.push_back(std::move(d));
        } catch (const YAML::Exception& e) {
            return R(Status::error(where + ": " + e.what()));
        }
    }
    return R(std::move(tools));
}

}  // namespace nirtrack::tool
