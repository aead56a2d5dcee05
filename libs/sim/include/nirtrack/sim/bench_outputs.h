// Files and messages the bench gives to the rest of the system: the plenoptic
// camera description (all the depth service may know about the camera) and
// the true calibration (only tests and evaluation may read it).
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/common/text_file.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {

// The description message of the rig's plenoptic camera, with the true
// thin-lens metric model z = (alpha v + beta) / (gamma v + 1).
// With `scenario`: the sensor noise of its plenoptic camera too (none when
// the scenario renders noise-free frames).
msg::PlenopticDescription plenoptic_description(const Rig& rig, const ScenarioOptions* scenario = nullptr);
// YAML with the true NIR intrinsics and distortion, world_T_nir,
// world_T_plenoptic and nir_T_plenoptic (4x4 row-major, mm).
std::string truth_yaml(const Rig& rig, const ScenarioOptions& scenario);

// The true calibration as calibration files, in the format the calibration
// service writes (OpenCV YAML): <dir>/calibration/nir.yaml,
// nir_T_plenoptic.yaml, world_T_nir.yaml (version "bench-truth"), and, for the
// tool scene, <dir>/fixture.yaml with the fixture's marker layout
// (match: auto). For tests until the calibration service runs.
msg::CameraCalibration bench_nir_calibration(const Rig& rig);
// nir_T_plenoptic and world_T_nir.
std::vector<msg::Registration> bench_registrations(const Rig& rig);
Status write_bench_calibration(const std::string& dir, const Rig& rig, const ScenarioOptions& scenario);

}  // namespace nirtrack::sim
