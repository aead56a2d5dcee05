// 6-DoF pose of a marker fixture ("tool") from its tracked markers: a
// least-squares rigid fit (Kabsch / Umeyama without scale, Eigen) of the
// fixture's marker layout to the measured 3D positions, with the fit RMS.
// Three non-collinear markers determine the pose, so a 4-marker fixture
// keeps a valid pose with one marker hidden.
//
// The fixture and its file: nirtrack/tool/tool_definition.h.
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/geometry/rigid_fit.h"
#include "nirtrack/tool/tool_definition.h"

namespace nirtrack::track {

struct ToolPoseResult {
    std::string name;
    geometry::RigidFit fit;
    int markers_used = 0;
    int markers_expected = 0;
};

// Depth of the markers of one tool that a depth frame did not measure, from
// those it did (a marker outside the plenoptic view, or whose surface the
// depth service could not match): the tool's layout is placed on the measured
// markers -- a rigid fit with >= 3 of them; with 2, `prior` (the tool's
// rotation from the last fit with >= 3) turned the least that lines the
// layout's pair up with the measured pair, since 2 points leave the rotation
// about their line free -- and each missed marker's depth is where its ray
// passes closest to its placed position. A missed marker whose ray passes
// farther than `max_ray_distance_mm` from it gets none (the layout does not
// fit what the NIR camera sees).
struct ToolDepthResult {
    std::map<uint32_t, double> z_mm;          // missed marker id -> depth (NIR frame z), mm
    std::optional<Eigen::Matrix3d> rotation;  // from a fit with >= 3 measured markers: the next prior
    double rms_mm = 0;                        // that fit's RMS (0 with 2 markers)
    int measured = 0;                         // measured markers of the tool used
};
// measured: id -> 3D position (NIR frame) at the depth frame's stamp;
// missed_rays: id -> the marker's ray at that stamp as the point at z = 1 mm
// ((u - cx)/fx, (v - cy)/fy, 1) in the undistorted NIR image.
ToolDepthResult depth_from_tool(const tool::ToolDefinition& tool,
                                const std::map<uint32_t, Eigen::Vector3d>& measured,
                                const std::map<uint32_t, Eigen::Vector3d>& missed_rays,
                                const std::optional<Eigen::Matrix3d>& prior, double max_ray_distance_mm);

// The tool's pose from one NIR image of its markers (perspective-n-point):
// Gauss-Newton on the 6 pose parameters from `initial`, minimising the
// markers' reprojection error in normalised image coordinates. A known
// layout's size in the image is its distance: with the bench's 8 mm square
// at 250 mm (93 px apart) and 0.02 px centres, z to ~0.05 mm in every 20 Hz
// frame -- where the plenoptic depth comes at 5 Hz, 0.15 s late, at
// 0.3-0.5 mm per marker. Its absolute z is only as good as the focal length
// and the layout, so the tracker anchors it to the plenoptic depth (an
// offset; pipeline.cpp).
struct ToolPnP {
    bool valid = false;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // camera_T_tool
    std::map<uint32_t, double> z_mm;                         // each used marker's z in that pose
    std::map<uint32_t, double> z_sigma_mm;  // ... its standard deviation from the centres' noise
    double rms = 0;                         // reprojection RMS, normalised coordinates (x fx: pixels)
    int markers = 0;
    std::string why_invalid;
};
// normalized: id -> ((u - cx)/fx, (v - cy)/fy) of the undistorted centre;
// sigma_normalized: a centre's noise in the same units; sigma_each, if
// given, each marker's own (a blurred blob under tissue weighs less).
ToolPnP pnp_tool(const tool::ToolDefinition& tool, const std::map<uint32_t, Eigen::Vector2d>& normalized,
                 const Eigen::Isometry3d& initial, double sigma_normalized, int min_markers = 4,
                 const std::map<uint32_t, double>* sigma_each = nullptr);
// The same with the rotation held at initial's: only the translation is
// solved, from two markers or more (their image separation gives the
// distance). For a tool partly hidden for a moment, whose rotation is its last
// full pose's; rotation_sigma_rad (how far it may have turned since) adds to
// each marker's z sigma its lever arm from the seen markers' centre.
ToolPnP pnp_tool_translation(const tool::ToolDefinition& tool,
                             const std::map<uint32_t, Eigen::Vector2d>& normalized,
                             const Eigen::Isometry3d& initial, double sigma_normalized,
                             double rotation_sigma_rad,
                             const std::map<uint32_t, double>* sigma_each = nullptr);

// Tool poses from the markers' current 3D positions (id -> position).
class ToolEstimator {
public:
    explicit ToolEstimator(std::vector<tool::ToolDefinition> tools) : tools_(std::move(tools)) {}
    std::vector<ToolPoseResult> update(const std::map<uint32_t, Eigen::Vector3d>& positions);
    const std::vector<tool::ToolDefinition>& tools() const { return tools_; }
    void forget_matches();  // auto-match tools match again (after a tracker reset)

private:
    std::vector<tool::ToolDefinition> tools_;
};

}  // namespace nirtrack::track
