// The options of nirtrack-sim, each declared beside its field: the
// scenario (scenario.h), the served cameras, the references and the oracle
// depth. `nirtrack-sim --print-config` prints them with their documentation.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/sim/scenario.h"

namespace nirtrack::sim {

struct SimOptions {
    ScenarioOptions scenario;
    std::vector<std::string> gige_cameras{"nir", "plenoptic"};
    std::string nir_address = "127.0.0.1";
    std::string plenoptic_address = "127.0.0.2";
    std::string nir_serial = "NIR";
    std::string plenoptic_serial = "PLENOPTIC";
    bool publish_frames = false;
    bool references = true;
    std::string output_dir = "bench-out";
    bool raw_snapshot = true;
    double robot_rate_hz = 100.0;
    double robot_noise_mm = 0.05;  // KUKA LWR 4+ repeatability
    double tracker_rate_hz = 60.0;
    double tracker_rms_mm = 0.35;  // NDI Polaris Hybrid
    bool oracle_depth = false;     // stand-in for nirtrack-depth: true depth on plenoptic/depth
    double oracle_depth_delay_ms = 150.0;
    double oracle_depth_noise_mm = 0.2;
    double oracle_depth_scale = 0.5;
    std::string plenoptic_still;  // a real raw image served as the plenoptic camera's frames

    void declare(ConfigSchema& s);
    Status validate() const;
};

}  // namespace nirtrack::sim
