// The options of nirtrack-calibrate, each declared beside its field: the
// service (calibrate.*), the board workflow (board.*, intrinsics.*, metric.*)
// and the robot workflow (robot.*). `nirtrack-calibrate --print-config`
// prints them with their documentation, type, range and default.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/common/cli.h"
#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"

namespace nirtrack::calibrate {

struct CalibrateOptions {
    std::string workflow = "serve";
    std::string dir = "calibration";
    bool serve_after = false;
    int serve_poll_ms = 1000;

    BoardSpec board;
    std::vector<std::string> cameras = {"nir", "plenoptic"};
    std::vector<std::string> steps = {"intrinsics", "registration", "metric"};
    std::string nir_topic = "nir/image";
    std::string plenoptic_topic = "plenoptic/total_focus";
    std::string depth_topic = "plenoptic/depth";
    int views = 20;
    int pairs = 10;
    double timeout_s = 300;
    double min_view_change = 0.02;
    double still_px = 0.75;
    double min_coverage = 0.8;
    double plenoptic_min_coverage = 0.6;
    double max_principal_sigma_px = 0.35;
    double saddle_sigma_px = 2.0;
    double plenoptic_saddle_sigma_px = 0.0;
    double sync_tolerance_ms = 1.0;
    std::string nir_distortion = "plumb_bob";
    std::string plenoptic_distortion = "none";
    std::string plenoptic_model = "description";
    bool fix_k3 = true;
    double metric_margin_mm = 1.0;
    double metric_min_confidence = 0.0;
    int metric_frames_per_view = 3;
    double metric_min_span_mm = 10.0;
    std::string metric_samples_file;

    std::string robot_topic = "sim/robot";
    std::string markers_topic = "tracking/markers";
    std::string tools_topic = "tracking/tools";
    std::string robot_tool;
    std::string fixture_file;
    std::string robot_method = "reprojection";
    std::string base_frame = "world";
    int robot_samples = 150;
    double robot_timeout_s = 120;
    double robot_min_step_mm = 2.0;
    bool robot_hand_eye = true;  // also estimate the fixture on the robot's flange (flange_T_fixture)

    void declare(ConfigSchema& s);
    // The command line's shortcuts for keys (--dir, --views, --cameras, --timeout, --fixture, --samples).
    static void add_arguments(ArgParser& a, std::vector<std::string>& assignments);
    Status validate() const;

    bool has_camera(const std::string& c) const;
    bool has_step(const std::string& s) const;
};

}  // namespace nirtrack::calibrate
