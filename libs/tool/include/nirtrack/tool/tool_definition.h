// A marker fixture ("tool"): its name, its markers' layout in the tool frame
// and the tracker ids they carry, and the file that defines it.
//
// Fixture file (YAML):
//   tools:
//     - name: fixture
//       max_fit_rms_mm: 1.5          # poses worse than this are flagged invalid
//       layout_tolerance_mm: 0.1     # how far a marker may sit from its position (default 0:
//                                    # machined and measured); the tracker's tools.pose_anchor auto
//                                    # ties such a tool's pose z to the depth
//       markers:                      # layout in the tool frame, mm
//         - {id: 0, position_mm: [-4, -4, 0]}
//         - {id: 1, position_mm: [ 4, -4, 0]}
//   `id` is the tracker's marker id. Without ids (`match: auto`), the
//   tracker's markers are matched to the layout once, by the assignment with
//   the smallest fit RMS, and that match is kept.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::tool {

struct ToolDefinition {
    std::string name;
    bool auto_match = false;
    double max_fit_rms_mm = 1.5;
    double layout_tolerance_mm = 0.0;        // each marker within this of its layout position (0: exact)
    std::vector<int> marker_ids;             // tracker ids (auto_match: filled once matched)
    std::vector<Eigen::Vector3d> layout_mm;  // same order
};

// The layout tolerance as a share of the layout's size (the RMS distance of its markers from their
// centroid): what its pose's scale, and so its z, may be off by.
double relative_layout_tolerance(const ToolDefinition& tool);

// Parses a fixture file; errors name the file, the tool and the field.
Result<std::vector<ToolDefinition>> load_tool_definitions(const std::string& path);

}  // namespace nirtrack::tool
