// Registrations and the plenoptic metric model, from board views and robot
// poses. Plain library, no DDS.
//
// - Camera-to-camera registration (seed paper eqs. 1-3): simultaneous board
//   views give each camera's pose relative to the board; the transform
//   between the cameras is estimated over all views at once (OpenCV
//   stereoCalibrate with both intrinsics fixed: one transform and the board
//   poses minimising both cameras' reprojection error), with the spread of
//   the single-view estimates reported as residuals.
// - Metric model of the plenoptic camera: z = (alpha v + beta) / (gamma v + 1)
//   fitted to (virtual depth, metric depth) samples from board views whose
//   pose is known: the median virtual depth of every 1 mm depth bin, bins
//   that disagree with the nominal (description) model dropped, least squares
//   in z over the bins.
// - Robot-to-camera registration: Umeyama (rigid, no scale) between tracked
//   marker positions in the NIR frame and the same markers in the robot base
//   frame (robot pose x fixture layout), optionally refined by minimising the
//   markers' reprojection error in the NIR image, which does not depend on
//   the depth's accuracy.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/common/result.h"

namespace nirtrack::calibrate {

// ---------------------------------------------------------------- camera to camera
struct ViewPair {
    std::vector<Eigen::Vector2d> a;  // corners in camera A
    std::vector<Eigen::Vector2d> b;  // the same board, same instant, in camera B
};

struct RegistrationResult {
    Eigen::Isometry3d a_T_b = Eigen::Isometry3d::Identity();
    double reprojection_rms_px = 0;  // joint solution, both cameras
    double residual_rms_mm = 0;      // single-view estimates against the joint one
    double residual_rms_rad = 0;
    int views = 0;
    std::vector<Eigen::Isometry3d> a_T_board;  // per view, from camera A alone
    std::string summary;
};

Result<RegistrationResult> register_cameras(const BoardSpec& spec, const CameraModel& a, const CameraModel& b,
                                            const std::vector<ViewPair>& views, int min_views = 4);

// ---------------------------------------------------------------- metric depth model
struct MetricSample {
    double v = 0;     // measured virtual depth
    double z_mm = 0;  // metric depth of the same point (known board pose)
    float confidence = 1;
    float edge_mm = 0;  // distance from the nearest square edge on the board (diagnosis)
};

struct MetricModel {
    double alpha = 0, beta = 0, gamma = 0;
    double z_min_mm = 0, z_max_mm = 0;  // range of the depth bins it was fitted to
    double rms_mm = 0;                  // residual in z over those bins
    int samples = 0;                    // samples given
    int outliers = 0;                   // depth bins dropped (disagreeing with the nominal model)
    double z(double v) const { return (alpha * v + beta) / (gamma * v + 1.0); }
    double v(double z_mm) const { return (beta - z_mm) / (gamma * z_mm - alpha); }
};

struct MetricFitOptions {
    int min_samples = 200;
    double min_z_span_mm = 10.0;  // samples must cover at least this depth range
    int min_bin_samples = 50;     // with a nominal model: samples per 1 mm depth bin
    double max_bin_deviation =
        0.05;  // bins whose median v is farther from the nominal model (relative) are dropped
    // The depth range the model is for (the description's valid range); samples outside it are not
    // used (the matching saturates at its search range's ends, which lie beyond it). 0, 0: all.
    double z_min_mm = 0, z_max_mm = 0;
};

// `nominal`: the model the fit starts from and checks the depth bins against
// (the description's thin lens).
Result<MetricModel> fit_metric_model(const std::vector<MetricSample>& samples, const MetricModel& nominal,
                                     const MetricFitOptions& options = {});

// Samples of a depth image on a board at a known pose: every pixel with a
// virtual depth whose ray meets the board inside its inner-corner area (less
// `margin_mm`); z of that intersection. Depth-image pinhole fx.. from the
// message.
struct DepthGrid {
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    const float* virtual_depth = nullptr;
    const float* confidence = nullptr;  // may be null
};
std::vector<MetricSample> board_depth_samples(const DepthGrid& depth, const Eigen::Isometry3d& camera_T_board,
                                              const BoardSpec& spec, double margin_mm, double min_confidence);

// ---------------------------------------------------------------- robot to camera
struct PointPair {
    Eigen::Vector3d camera_mm;    // tracked, camera frame
    Eigen::Vector3d base_mm;      // the same marker in the robot base frame
    Eigen::Vector2d pixel{0, 0};  // its measured (distorted) image position, for the refinement
    bool has_pixel = false;
};

struct RobotRegistrationResult {
    Eigen::Isometry3d base_T_camera = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d umeyama_base_T_camera = Eigen::Isometry3d::Identity();
    double residual_rms_mm = 0;      // 3D residual of the chosen solution
    double umeyama_rms_mm = 0;       // 3D residual of the Umeyama fit
    double reprojection_rms_px = 0;  // 0 unless refined
    bool refined = false;
    int pairs = 0;
    std::string summary;
};

// Errors: fewer than `min_pairs`, positions (nearly) collinear, non-finite input.
// `camera` given: refine by reprojection of the pairs that have pixels.
Result<RobotRegistrationResult> register_robot(const std::vector<PointPair>& pairs, const CameraModel* camera,
                                               int min_pairs = 20);

// One fixture pose: the robot's pose of its tool frame and what the tracker
// saw of the fixture at the same instant.
struct FixtureSample {
    Eigen::Isometry3d base_T_tool = Eigen::Isometry3d::Identity();       // the robot's pose (of its flange)
    bool has_pose = false;                                               // the tracker's pose below is set
    Eigen::Isometry3d camera_T_fixture = Eigen::Isometry3d::Identity();  // the tracker's pose of the fixture
    Eigen::Vector3d centroid_camera_mm{0, 0, 0};     // tracked centre of the fixture's markers
    std::vector<Eigen::Vector3d> markers_camera_mm;  // tracked markers near the fixture
    std::vector<Eigen::Vector2d> markers_pixel;      // their (distorted) image positions
};

// Robot-to-camera registration from fixture samples and the fixture's marker
// layout (tool frame). Stage 1: Umeyama on the fixture centroids (how the
// tracker oriented the fixture does not matter -- a symmetric layout leaves
// its axes ambiguous); stage 2: each tracked marker paired with the layout
// marker that stage 1 predicts nearest (within max_match_mm), then
// register_robot on those pairs.
Result<RobotRegistrationResult> register_robot_fixture(const std::vector<FixtureSample>& samples,
                                                       const std::vector<Eigen::Vector3d>& layout,
                                                       const CameraModel* camera, double max_match_mm = 2.0,
                                                       int min_pairs = 20);

// Hand-eye: the robot reports its flange's pose A_i (FixtureSample.base_T_tool), the fixture sits on
// the flange with an unknown flange_T_fixture X, and the camera sees the fixture's markers:
// p_ij = base_T_camera^-1 A_i X m_j. Solves base_T_camera Y and X together:
// 1. A_i X = Y B_i with B_i the tracker's fixture poses: X's rotation from the pairs' rotation
//    axes (Park & Martin, "Robot sensor calibration: solving AX = XB on the Euclidean group",
//    IEEE T-RA 10(5), 1994), its translation by least squares, Y averaged;
// 2. refined on the markers: each tracked marker paired with the layout marker predicted nearest
//    (within max_match_mm), then Y and X fitted in turn (rigid fits) until they settle.
// The offset is observable only if the poses rotate about two axes: when no two poses are more than
// min_rotation_deg apart, X stays the identity (offset_estimated false) and Y is
// register_robot_fixture's.
struct HandEyeResult {
    Eigen::Isometry3d base_T_camera = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d flange_T_fixture = Eigen::Isometry3d::Identity();
    bool offset_estimated = false;
    double rotation_span_deg = 0;  // the largest rotation between two of the poses
    double residual_rms_mm = 0;    // of the markers at the solution
    int poses = 0, pairs = 0;
    std::string summary;
};
Result<HandEyeResult> register_robot_hand_eye(const std::vector<FixtureSample>& samples,
                                              const std::vector<Eigen::Vector3d>& layout,
                                              double min_rotation_deg = 10.0, double max_match_mm = 2.0,
                                              int min_pairs = 20);

}  // namespace nirtrack::calibrate
