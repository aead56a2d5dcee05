// The robot workflow of nirtrack-calibrate, without DDS: fixture samples
// collected from the robot's poses and the tracker's markers and tool poses,
// and the registration <base>_T_nir solved from them.
//
// RobotCollection takes messages from any thread and works on them in
// step(). A tool pose of the fixture with all its markers becomes a sample
// when the robot's pose at its exposure stamp can be interpolated (between
// samples less than 50 ms apart) and the fixture moved at least
// robot.min_step_mm since the last sample. The sample holds the tracked
// markers near the fixture, whatever the tracker named them. Marker arrays
// with predicted positions (track.predict_to_publish) are refused: they are
// not where the markers were at the exposure.
#pragma once

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/calibrate/extrinsics.h"
#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/calibrate/options.h"
#include "nirtrack/calibrate/store.h"
#include "nirtrack/common/result.h"
#include "nirtrack/msg/bench.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/tracking.h"
#include "nirtrack/tool/tool_definition.h"

namespace nirtrack::calibrate {

// The tool robot.tool names in robot.fixture_file (empty: the first).
Result<tool::ToolDefinition> load_robot_tool(const CalibrateOptions& o);

// What the robot workflow starts from: the fixture, and the NIR intrinsics
// of the current calibration (required by robot.method reprojection).
struct RobotSetup {
    tool::ToolDefinition tool;
    std::optional<CameraModel> nir;
};
Result<RobotSetup> prepare_robot(const CalibrateOptions& o, const LoadedCalibration& current);

class RobotCollection {
public:
    RobotCollection(const CalibrateOptions& o, tool::ToolDefinition tool);

    // Inputs, from any thread. add_markers() is false for a refused
    // (predicted) array; the first refusal is logged as an error.
    void add_robot(const msg::RobotPose& p);
    bool add_markers(const msg::MarkerArray& m);
    void add_tools(const msg::ToolPoseArray& t);

    // Turns the tool poses that arrived into samples; every 3 s it logs the
    // count and returns a progress message to publish.
    std::optional<msg::CalibrationProgress> step();
    bool done() const { return static_cast<int>(samples_.size()) >= o_.robot_samples; }

    const std::vector<FixtureSample>& samples() const { return samples_; }
    const tool::ToolDefinition& tool() const { return tool_; }
    const CalibrateOptions& options() const { return o_; }

private:
    std::optional<Eigen::Isometry3d> robot_at(int64_t stamp) const;  // under mutex_

    const CalibrateOptions& o_;
    tool::ToolDefinition tool_;
    Eigen::Vector3d layout_centroid_{0, 0, 0};
    double layout_radius_ = 0;

    std::mutex mutex_;
    std::deque<msg::RobotPose> robot_;
    std::deque<msg::MarkerArray> markers_;
    std::deque<msg::ToolPoseArray> tool_poses_;
    std::atomic<bool> refused_predicted_{false};

    std::vector<FixtureSample> samples_;
    std::optional<Eigen::Vector3d> last_position_;
    int64_t done_stamp_ = 0;
    std::chrono::steady_clock::time_point last_log_;
};

// A solved robot workflow: the registration and the version's quality map.
struct RobotCalibration {
    msg::Registration registration;                     // <base>_T_nir
    std::optional<msg::Registration> flange_T_fixture;  // robot.hand_eye, when the poses allowed it
    std::map<std::string, std::string> quality;
    std::string summary;
};

// `nir` is needed for robot.method reprojection.
Result<RobotCalibration> solve_robot(const RobotCollection& c, const std::optional<CameraModel>& nir);

// <base>_T_nir.yaml (and flange_T_fixture.yaml) in a calibration version's folder.
Status write_robot_calibration(const RobotCalibration& cal, const std::string& dir);

}  // namespace nirtrack::calibrate
