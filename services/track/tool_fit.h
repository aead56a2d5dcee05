// 6-DoF pose of a marker fixture ("tool") from its tracked markers: a
// least-squares rigid fit (Kabsch / Umeyama without scale, Eigen) of the
// fixture's marker layout to the measured 3D positions, with the fit RMS.
// Three non-collinear markers determine the pose, so a 4-marker fixture
// keeps a valid pose with one marker hidden.
//
// Fixture file (YAML):
//   tools:
//     - name: fixture
//       max_fit_rms_mm: 1.5          # poses worse than this are flagged invalid
//       markers:                      # layout in the tool frame, mm
//         - {id: 0, position_mm: [-4, -4, 0]}
//         - {id: 1, position_mm: [ 4, -4, 0]}
//   `id` is the tracker's marker id. Without ids (`match: auto`), the
//   tracker's markers are matched to the layout once, by the assignment with
//   the smallest fit RMS, and that match is kept.
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::track {

struct RigidFit {
    bool valid = false;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // measured_T_model
    double rms_mm = 0;
    int points = 0;
    std::string why_invalid;
};

// Fits measured = pose * model over corresponding pairs (>= 3, not collinear).
RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& measured);

struct ToolDefinition {
    std::string name;
    bool auto_match = false;
    double max_fit_rms_mm = 1.5;
    std::vector<int> marker_ids;                 // tracker ids (auto_match: filled once matched)
    std::vector<Eigen::Vector3d> layout_mm;      // same order
};

// Parses a fixture file; errors name the file, the tool and the field.
Result<std::vector<ToolDefinition>> load_tool_definitions(const std::string& path);

struct ToolPoseResult {
    std::string name;
    RigidFit fit;
    int markers_used = 0;
    int markers_expected = 0;
};

// Tool poses from the markers' current 3D positions (id -> position).
class ToolEstimator {
public:
    explicit ToolEstimator(std::vector<ToolDefinition> tools) : tools_(std::move(tools)) {}
    std::vector<ToolPoseResult> update(const std::map<uint32_t, Eigen::Vector3d>& positions);
    const std::vector<ToolDefinition>& tools() const { return tools_; }
    void forget_matches();  // auto-match tools match again (after a tracker reset)

private:
    std::vector<ToolDefinition> tools_;
};

}  // namespace nirtrack::track
