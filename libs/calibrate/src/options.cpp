#include "nirtrack/calibrate/options.h"

#include <algorithm>

namespace nirtrack::calibrate {

void CalibrateOptions::declare(ConfigSchema& s) {
    s.add("calibrate.workflow", &workflow,
          "serve: publish the current calibration; board or robot: run that workflow",
          {"serve", "board", "robot"});
    s.add("calibrate.dir", &dir, "calibration directory (versions/, current -> the version in force)");
    s.add("calibrate.serve_after", &serve_after,
          "after a successful workflow, keep serving instead of exiting");
    s.add("calibrate.serve_poll_ms", &serve_poll_ms,
          "serve: how often DIR/current is checked for a new version", 100, 60000);
    s.add("board.cols", &board.cols, "inner corners along the board's x (11 squares: 10)", 3, 100);
    s.add("board.rows", &board.rows, "inner corners along the board's y (10 squares: 9)", 3, 100);
    s.add("board.square_mm", &board.square_mm, "square size, mm", 0.1, 1000.0);
    s.add("board.origin_square_white", &board.origin_square_white,
          "the square between inner corners (0,0) and (1,1) is white (fixes the board's orientation)");
    s.add("board.cameras", &cameras,
          "cameras to calibrate: nir and/or plenoptic (both: also their registration)");
    s.add("board.steps", &steps,
          "intrinsics, registration (needs both cameras), metric (plenoptic metric model)");
    s.add("board.nir_topic", &nir_topic, "NIR images");
    s.add("board.plenoptic_topic", &plenoptic_topic, "plenoptic total-focus images (depth service)");
    s.add("board.depth_topic", &depth_topic, "plenoptic depth images with virtual depth (metric model)");
    s.add("board.views", &views, "views to collect per camera (intrinsics)", 4, 500);
    s.add("board.pairs", &pairs, "simultaneous views of both cameras to collect (registration, metric model)",
          4, 500);
    s.add("board.timeout_s", &timeout_s,
          "give up collecting after this long (solve with what there is if enough)", 1.0, 86400.0);
    s.add("board.min_view_change", &min_view_change,
          "a new view's corners move this much (fraction of image width) from every kept view", 0.0, 1.0);
    s.add("board.min_coverage", &min_coverage,
          "the NIR camera is done when its views also cover this part of the image (8 x 6 cells; at 0.6 the "
          "principal point "
          "was up to 1.9 px off on the bench)",
          0.0, 1.0);
    s.add("board.max_principal_sigma_px", &max_principal_sigma_px,
          "the NIR camera is done only when the fit's standard deviation of the principal point is at most "
          "this, px (0: no check)",
          0.0, 100.0);
    s.add("board.saddle_sigma_px", &saddle_sigma_px,
          "NIR corners: after cornerSubPix, the saddle point of a quadratic fitted to the image smoothed by "
          "this, px (0: cornerSubPix only)",
          0.0, 10.0);
    s.add("board.plenoptic_saddle_sigma_px", &plenoptic_saddle_sigma_px,
          "the same for the plenoptic total-focus images (0: cornerSubPix only; the saddle fit is not stable "
          "on them)",
          0.0, 10.0);
    s.add(
        "board.plenoptic_min_coverage", &plenoptic_min_coverage,
        "the same for the plenoptic camera (its field is small: the whole board in view reaches about 0.75)",
        0.0, 1.0);
    s.add("board.still_px", &still_px,
          "a view is kept only if no corner moved more than this since the previous frame", 0.01, 100.0);
    s.add("board.sync_tolerance_ms", &sync_tolerance_ms,
          "NIR and plenoptic frames are simultaneous when their exposures overlap by at least this long", 0.0,
          100.0);
    s.add("intrinsics.nir_distortion", &nir_distortion, "NIR lens distortion model", {"plumb_bob", "none"});
    s.add("intrinsics.plenoptic_distortion", &plenoptic_distortion, "total-focus image distortion model",
          {"plumb_bob", "none"});
    s.add(
        "intrinsics.plenoptic_model", &plenoptic_model,
        "pinhole of the plenoptic total-focus image used for registration and the metric model: description "
        "(the virtual grid the depth service computes points on; Zhang's result is reported against it) or "
        "zhang",
        {"description", "zhang"});
    s.add("intrinsics.fix_k3", &fix_k3, "keep k3 = 0 (moderate lenses; a free k3 overfits)");
    s.add("metric.margin_mm", &metric_margin_mm, "depth samples this far inside the board's corner area only",
          0.0, 20.0);
    s.add("metric.min_confidence", &metric_min_confidence, "depth samples with at least this confidence", 0.0,
          1.0);
    s.add("metric.frames_per_view", &metric_frames_per_view,
          "depth frames used per kept board view (its latest)", 1, 50);
    s.add("metric.min_span_mm", &metric_min_span_mm, "board depths must span at least this range", 1.0,
          1000.0);
    s.add("metric.samples_file", &metric_samples_file,
          "if set: write the (virtual depth, metric depth) samples as CSV (diagnosis)");
    s.add("robot.robot_topic", &robot_topic, "RobotPose of the robot holding the fixture (bench: sim/robot)");
    s.add("robot.markers_topic", &markers_topic, "tracked markers");
    s.add("robot.tools_topic", &tools_topic, "tracked tool poses (associate markers with the fixture)");
    s.add("robot.tool", &robot_tool, "tool name in the fixture file (empty: the first)");
    s.add("robot.fixture_file", &fixture_file,
          "fixture file: marker layout in the robot's tool frame (the tracker's tools file)");
    s.add("robot.method", &robot_method,
          "umeyama: 3D fit only; reprojection: then refine on the markers' NIR pixels",
          {"umeyama", "reprojection"});
    s.add("robot.base_frame", &base_frame, "name of the robot base frame (registration <base>_T_nir)");
    s.add("robot.hand_eye", &robot_hand_eye,
          "the robot reports its flange, with the fixture on it at an unknown offset: estimate that offset "
          "(registration flange_T_fixture) with <base>_T_nir from the same poses (needs the fixture turned "
          "about two axes by 10 degrees or more; else the robot's pose is taken as the fixture's); false: "
          "the robot's pose is the fixture's");
    s.add("robot.samples", &robot_samples, "fixture poses to collect", 10, 100000);
    s.add("robot.timeout_s", &robot_timeout_s, "give up collecting after this long", 1.0, 86400.0);
    s.add("robot.min_step_mm", &robot_min_step_mm, "a new sample only after the fixture moved this far", 0.0,
          100.0);
}

void CalibrateOptions::add_arguments(ArgParser& a, std::vector<std::string>& as) {
    a.alias_for_key("--dir", "calibrate.dir", &as, "DIR", "calibration directory");
    a.alias_for_key("--views", "board.views", &as, "N", "views per camera (board)");
    a.alias_for_key("--cameras", "board.cameras", &as, "LIST", "nir, plenoptic or [nir,plenoptic] (board)");
    a.alias_for_key("--timeout", "board.timeout_s", &as, "S", "collection time limit, s (board)");
    a.alias_for_key("--fixture", "robot.fixture_file", &as, "FILE", "fixture layout (robot)");
    a.alias_for_key("--samples", "robot.samples", &as, "N", "fixture poses (robot)");
}

Status CalibrateOptions::validate() const {
    if (Status st = board.validate(); !st) return st;
    for (const auto& c : cameras) {
        if (c != "nir" && c != "plenoptic")
            return Status::error("board.cameras: '" + c + "' (nir or plenoptic)");
    }
    for (const auto& s : steps) {
        if (s != "intrinsics" && s != "registration" && s != "metric")
            return Status::error("board.steps: '" + s + "' (intrinsics, registration, metric)");
    }
    if (workflow == "robot" && fixture_file.empty())
        return Status::error("robot workflow: robot.fixture_file is required (--fixture FILE)");
    return Status::ok();
}

bool CalibrateOptions::has_camera(const std::string& c) const {
    return std::find(cameras.begin(), cameras.end(), c) != cameras.end();
}
bool CalibrateOptions::has_step(const std::string& s) const {
    return std::find(steps.begin(), steps.end(), s) != steps.end();
}

}  // namespace nirtrack::calibrate
