// The messages the bench publishes besides its camera frames: the ground
// truth of each NIR frame, the robot's and the optical tracker's poses with
// their datasheet noise, a frame message for direct publishing, and the
// oracle depth (the true depth standing in for nirtrack-depth).
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "nirtrack/msg/bench.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/sim/nir_renderer.h"
#include "nirtrack/sim/plenoptic_renderer.h"
#include "nirtrack/sim/scenario.h"
#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {

// The truth of a rendered NIR frame (sim/ground_truth): the fixture's pose
// and each marker's position in the world, NIR and plenoptic frames, its
// pixel, whether it is in view and how much of its light comes through.
msg::GroundTruth ground_truth(const Rig& rig, const SceneState& scene, const NirFrameTruth& truth,
                              int64_t stamp, uint64_t nir_seq);

// `pose` with isotropic Gaussian noise of `rms_mm` (3D RMS) on its translation.
Transform noisy_pose(const Transform& pose, double rms_mm, std::mt19937_64& rng);

// sim/robot: the robot's reported pose of the fixture, with its repeatability as noise.
// flange_T_fixture: the fixture on the robot's flange (realistic preset): the robot reports the
// flange's pose, scene.world_T_tool x flange_T_fixture^-1 (child frame "tool/flange").
msg::RobotPose robot_pose_message(const SceneState& scene, int64_t stamp, double noise_mm,
                                  std::mt19937_64& rng,
                                  const Transform& flange_T_fixture = Transform::Identity());

// sim/optical_tracker: the fixture seen by an optical tracker beside the
// rig. Blood and tissue cover its markers too, and a passing shaft that
// hides the NIR markers (least visibility below one half) hides them; then
// the pose is not visible and draws no noise.
msg::OpticalTrackerPose tracker_pose_message(const SceneState& scene, const ScenarioOptions& s,
                                             double min_visibility, int64_t stamp, double rms_mm,
                                             std::mt19937_64& rng);

// A mono8 frame message for the direct-publishing path, pixels allocated once.
msg::Image mono8_frame(const std::string& camera, int width_px, int height_px, double exposure_us,
                       double gain);

// The true scene depth on the plenoptic virtual-image grid (scaled), with
// Gaussian noise per pixel: what a perfect depth service would publish.
class OracleDepth {
public:
    OracleDepth(const ScenarioOptions& s, const Rig& rig, const msg::PlenopticDescription& description,
                double scale, double noise_mm);
    // Depth frame `n` of the plenoptic camera, exposure middle at `te_s`,
    // stamped `stamp`; valid until the next call.
    msg::DepthImage& render(uint64_t n, double te_s, int64_t stamp);

private:
    const ScenarioOptions& s_;
    const Rig& rig_;
    PlenopticRenderer renderer_;
    double noise_mm_;
    msg::DepthImage depth_;
    std::mt19937_64 rng_;
    std::normal_distribution<float> noise_;
};

}  // namespace nirtrack::sim
