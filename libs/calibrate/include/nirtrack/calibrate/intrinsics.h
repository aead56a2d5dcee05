// Camera intrinsics from checkerboard views (Zhang's method, OpenCV
// calibrateCamera), board poses, and the view collector that guides an
// operator and keeps only new, diverse views. Plain library, no DDS.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/common/result.h"

namespace nirtrack::calibrate {

// Pinhole + plumb_bob distortion (OpenCV order k1 k2 p1 p2 k3), pixels.
struct CameraModel {
    int width = 0;
    int height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    std::array<double, 5> distortion{};
    double rms_px = 0;  // reprojection RMS over the views it was fitted to
    int views = 0;
    // Standard deviations of fx, fy, cx, cy from the fit (px; 0: unknown):
    // how well the views determine them (the principal point is the weakest).
    std::array<double, 4> sigma_px{};
};

// A rough model for guidance before any solution exists: principal point at
// the centre, the given focal length, no distortion.
CameraModel guess_model(int width, int height, double focal_px);

// camera_T_board of one view (solvePnP: IPPE, then Levenberg-Marquardt),
// and its reprojection RMS.
struct BoardPose {
    bool valid = false;
    Eigen::Isometry3d camera_T_board = Eigen::Isometry3d::Identity();
    double rms_px = 0;
};
BoardPose board_pose(const CameraModel& model, const BoardSpec& spec,
                     const std::vector<Eigen::Vector2d>& corners);

// Pixels of board points seen through `model` at camera_T_board.
std::vector<Eigen::Vector2d> project(const CameraModel& model, const Eigen::Isometry3d& camera_T_board,
                                     const std::vector<Eigen::Vector3d>& points);

struct IntrinsicsOptions {
    std::string distortion = "plumb_bob";  // plumb_bob (k1 k2 p1 p2, k3 if !fix_k3) or none
    bool fix_k3 = true;
    int min_views = 6;
    // Views whose own RMS exceeds this many times the median are dropped once
    // and the solution recomputed (a misdetected or blurred view).
    double outlier_view_factor = 3.0;
    double min_tilt_range_deg = 5.0;  // poses with less tilt spread are degenerate for Zhang
};

struct IntrinsicsResult {
    CameraModel model;
    std::vector<BoardPose> poses;  // per input view (invalid for a dropped view)
    std::vector<int> dropped_views;
    std::string summary;  // one line for logs
};

// Errors: too few views, degenerate poses (tilt spread), a solution with the
// principal point outside the image or non-finite parameters.
Result<IntrinsicsResult> calibrate_intrinsics(const BoardSpec& spec,
                                              const std::vector<std::vector<Eigen::Vector2d>>& views,
                                              int width, int height, const IntrinsicsOptions& options);

struct CollectOptions {
    int views_wanted = 20;
    double min_view_change =
        0.02;                // mean corner displacement to every kept view, fraction of the image width
    double still_px = 0.75;  // largest corner motion since the previous frame for a still board
    double min_tilt_change_rad = 0.05;  // ... or the board tilted this much more (about 3 degrees)
    double min_depth_change = 0.015;    // ... or moved this part of its distance nearer or farther
    // Complete: views_wanted views, this part of the image's cells covered,
    // and tilts spread this much about both axes.
    double min_coverage = 0.6;
    double min_tilt_range_deg = 20.0;
    // ... and, when > 0, the current solution's principal point determined
    // to this standard deviation (px) in both axes (CameraModel::sigma_px).
    double max_principal_sigma_px = 0.0;
};

struct ViewStats {
    int views = 0;
    double coverage = 0;          // 0..1 of an 8 x 6 grid of image cells
    double tilt_x_range_rad = 0;  // spread of board tilt about the camera x / y axes
    double tilt_y_range_rad = 0;
    double depth_range_mm = 0;
    std::string advice;
};

// Keeps new views: a detection is taken when the board is still (compared
// with the previous detection given) and differs from every kept view.
class ViewCollector {
public:
    ViewCollector(BoardSpec spec, int width, int height, CameraModel guess, CollectOptions options);

    // Offers a detection; `previous` is the same camera's previous detection
    // (stillness). Returns true if the view was kept; `why` says why not.
    bool offer(const BoardDetection& detection, const BoardDetection& previous, std::string* why = nullptr);
    // Whether a still, new detection would be kept (offer without keeping).
    bool acceptable(const BoardDetection& detection, const BoardDetection& previous,
                    std::string* why = nullptr) const;
    void keep(const BoardDetection& detection);

    const std::vector<std::vector<Eigen::Vector2d>>& views() const { return views_; }
    void set_model(const CameraModel& model);
    const CameraModel& model() const { return model_; }
    ViewStats stats() const;
    bool complete() const;  // enough views, coverage, tilt spread and (if asked) a determined principal point
    bool principal_point_determined() const;

private:
    BoardSpec spec_;
    int width_, height_;
    CameraModel model_;
    CollectOptions options_;
    std::vector<std::vector<Eigen::Vector2d>> views_;
    std::vector<BoardPose> poses_;  // of views_, with model_ (novelty and statistics)
};

}  // namespace nirtrack::calibrate
