// The bench scene at a given simulation time: camera rig, fixture / tissue
// pose and shape, markers, occluders, board. Pure functions of the scenario
// and the time, so a run is reproducible and any frame can be rendered out of
// order.
//
// World frame = robot base. The work volume (the paper's 50 x 50 x 30 mm,
// axes aligned with the plenoptic camera so that the paper path's diagonals
// are maximally misaligned with them) is centred at kWorkCenter. The
// plenoptic camera looks straight down at it from 200 mm; the NIR camera from
// 257 mm, 13.5 degrees off to the side.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "nirtrack/geometry/pinhole_camera.h"
#include "nirtrack/geometry/plenoptic_geometry.h"
#include "nirtrack/geometry/rigid.h"
#include "nirtrack/sim/scenario.h"

namespace nirtrack::sim {

using geometry::Transform;

inline const Eigen::Vector3d kWorkCenter{500.0, 0.0, 200.0};
// Half size of the fixture plate / tissue patch (tool frame, x and y), mm.
constexpr double kPlateHalfMm = 22.0;

struct Rig {
    Transform world_T_nir;
    Transform world_T_plenoptic;
    geometry::PinholeCamera nir;
    geometry::PlenopticGeometry plenoptic;
};

// The fixed bench rig for a scenario (cameras, presets).
Rig make_rig(const ScenarioOptions& scenario);
// Plenoptic presets: "bench" (1020 x 767, 22 um pixels, 11.66 px micro-images:
// an R12 binned 4 x 4 with 2x lenses) and "full" (R12: 4080 x 3068, 5.5 um,
// 23.31 px micro-images, 176 x 152 lenses).
geometry::PlenopticGeometry plenoptic_preset(const std::string& name);

// Offset of the fixture from the work centre at time t (mm, world), and its
// velocity (mm/s). world_T_tool = translation(kWorkCenter + offset) with
// the rotation of tool_rotation() (the identity on the ideal preset).
struct MotionSample {
    Eigen::Vector3d offset_mm;
    Eigen::Vector3d velocity_mm_s;
};
MotionSample motion_at(const ScenarioOptions& scenario, const Rig& rig, double t_s);
// Length of one loop of the paper path (mm): 4 diagonals, each centre ->
// corner -> opposite corner -> centre.
double paper_path_length_mm();

struct SceneMarker {
    uint32_t id = 0;
    Eigen::Vector3d position_world_mm;  // centre of the dome's base on the surface
    Eigen::Vector3d normal_world;       // surface normal (towards the cameras)
    double brightness = 1.0;            // relative emission (age decay, dye load as built)
    double radius_mm = 1.25;            // dome radius as built
    // The occlusion layer's thickness over the marker relative to its mean (LayerFilm), and its
    // gradient in the tool's plane, per mm.
    double layer_ratio = 1.0;
    Eigen::Vector2d layer_gradient_per_mm{0, 0};
};

struct SceneState {
    double t_s = 0.0;
    Transform world_T_tool;
    std::vector<SceneMarker> markers;
    bool board_visible = false;
    Transform world_T_board;            // board centre, board z towards the cameras
    bool shaft_present = false;         // tool_pass occluder
    Eigen::Vector3d shaft_point_world;  // a point on the shaft axis
    Eigen::Vector3d shaft_direction_world;
    double shaft_radius_mm = 0.0;
    // Occlusion layer over the markers (blood / tissue).
    double layer_transmission = 1.0;
    double layer_blur_mm = 0.0;
    // A cover over part of the surface (splash: a disc of blood; fold: a flap
    // of tissue up to a straight edge), in the world frame, on the surface.
    enum class Cover { kNone, kDisc, kHalfPlane };
    Cover cover = Cover::kNone;
    Eigen::Vector3d cover_point_world{0, 0, 0};   // disc centre, or a point on the edge
    Eigen::Vector3d cover_axis_world{1, 0, 0};    // half-plane: points from the covered side across the edge
    Eigen::Vector3d cover_along_world{0, 1, 0};   // ... along the edge
    Eigen::Vector3d cover_normal_world{0, 0, 1};  // the surface's normal (the disc's plane)
    double cover_radius_mm = 0.0;
    double cover_transmission = 1.0;       // of a marker's light under it
    double cover_blur_mm = 0.0;            // scatter blur of a marker under it (sigma)
    double cover_background_factor = 1.0;  // the background under it, relative
};

// NIR effective attenuation (sqrt(3 mu_a (mu_a + mu_s'))), per mm: whole blood
// at 804 nm (mu_a 0.648 / mm, mu_s 68.5 / mm, g 0.989: Roggan et al., "Optical
// properties of circulating human blood in the wavelength range 400-2500 nm",
// J Biomed Opt 4(1) 1999) and muscle (mu_a 0.054 / mm, mu_s' 0.467 / mm:
// Bashkatov et al., "Optical properties of skin, subcutaneous, and muscle
// tissues: a review", J Innov Opt Health Sci 4(1) 2011, Table 1).
constexpr double kBloodMuEffPerMm = 1.65;
constexpr double kMuscleMuEffPerMm = 0.29;

// Marker layout in the tool frame (grid, centred).
std::vector<Eigen::Vector2d> marker_layout(const ScenarioOptions& scenario);
// Height of the tissue surface above the tool plane at (x, y) (tool frame).
double surface_height_mm(const ScenarioOptions& scenario, double x_mm, double y_mm, double t_s);

// The tissue surface at one instant: the bulge's time factor evaluated once,
// then the height and its analytic gradient per point (the plenoptic renderer
// intersects it per ray; the same surface as surface_height_mm). A flat
// surface (height 0) for the tool scene.
class TissueSurface {
public:
    TissueSurface() = default;  // flat
    TissueSurface(const ScenarioOptions& scenario, double t_s);
    double height(double x_mm, double y_mm) const;
    // Height, with dh/dx and dh/dy.
    double height(double x_mm, double y_mm, double& dh_dx, double& dh_dy) const;

private:
    bool tissue_ = false;
    double bulge_mm_ = 0.0;  // the bulge's amplitude at this instant
};

SceneState scene_at(const ScenarioOptions& scenario, const Rig& rig, double t_s);

// Parses "x y z rx ry rz" (mm, degrees; rotation = Rz Ry Rx) into a pose,
// optionally followed by "hold S": the board stays S > 0 seconds at a board
// pose (*hold_s; 0 without it: board.pose_period_s).
bool parse_pose(const std::string& text, Transform& pose, double* hold_s = nullptr);

// The board pose shown at time t: the poses cycled, each for its hold
// (board.pose_period_s unless it has its own); -1 if none parses.
int board_pose_index(const ScenarioOptions& scenario, double t_s);

}  // namespace nirtrack::sim
