// What nirtrack-eval takes from a recording: the measured marker trajectories
// as the tracker published them, the robot reference and the optical
// tracker's poses. Only published data; the bench's ground truth is not read.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/eval/metrics.h"
#include "nirtrack/eval/registered.h"

namespace nirtrack::eval {

struct InputOptions {
    double skip_s = 1.0;             // leave out the first seconds (acquisition, first depth)
    bool include_predicted = false;  // also markers the tracker only predicted (occluded, no measurement)
    size_t tool_markers = 0;         // markers of the tool (0: the most frequent ids, up to 4)
    // Frame of the measured trajectories: "base" (position_base_mm: the tracker's positions in the
    // robot's base frame, through the calibrated world_T_nir), "nir" (position_nir_mm), or "auto"
    // (base when the tracker published it for every sample).
    std::string frame = "auto";
    // The fixture on the robot's flange, when the recording carries no flange_T_fixture
    // registration (a run on files, not on nirtrack-calibrate serve).
    std::optional<Eigen::Isometry3d> flange_T_fixture;
    // The robot's clock runs this far ahead of the hosts' (its stamps are moved back by it), ms.
    double robot_clock_offset_ms = 0.0;
};

struct RecordingData {
    std::map<uint32_t, TimedTrajectory> markers;                   // per marker id, in `frame`
    std::string frame;                                             // "base" or "nir"
    Eigen::Matrix3d nir_R_measured = Eigen::Matrix3d::Identity();  // for X/Y/Z in the NIR frame
    TimedTrajectory tool;  // average of the tool's markers, frames where all have 3D
    std::vector<uint32_t> tool_ids;
    Trajectory robot;  // the fixture's origin (world), robot stamps: base_T_tool's translation, or
                       // base_T_tool x flange_T_fixture's when the robot reports its flange
    // Where `robot` comes from: "fixture" (the robot reports the fixture), "flange + flange_T_fixture"
    // (its flange, through the calibrated offset on calibration/registration), or "flange, no
    // flange_T_fixture" (the positions are the flange's: the comparison is not meaningful).
    std::string robot_reference = "fixture";
    PoseTrajectory robot_poses;  // the fixture's pose (base_T_fixture) at the same stamps
    Trajectory optical;          // tracker_T_tool translation when visible
    uint64_t marker_frames = 0, tool_frames = 0;
    uint64_t optical_frames = 0, optical_visible = 0;
    std::map<std::string, uint64_t> depth_sources;  // marker samples by depth source
    // Per marker id, over every frame after the skip (Fig. 7: intensity; Fig. 6: rates).
    struct MarkerSummary {
        uint64_t frames = 0, tracking = 0, with_3d = 0;  // published, TRACKING, with measured 3D
        double peak_sum = 0, mean_sum = 0;  // of peak_intensity / mean_intensity, TRACKING frames
    };
    std::map<uint32_t, MarkerSummary> marker_summary;
    uint64_t frames_all_3d = 0;  // marker frames where every TRACKING marker had measured 3D
    // Last reported latency p50 per service instance (system/status), ms.
    std::map<std::string, double> service_latency_p50_ms;
    std::vector<double> latency_ms;  // arrival - exposure, per marker frame
    double duration_s = 0.0;         // first to last marker frame
    double evaluated_s = 0.0;        // ... after the skip: the span the rates are over
};

Result<RecordingData> read_recording(const std::string& path, const InputOptions& options = {});

}  // namespace nirtrack::eval
