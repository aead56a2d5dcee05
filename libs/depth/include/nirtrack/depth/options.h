// The options of nirtrack-depth, each declared beside its field (depth.*,
// match.*). `nirtrack-depth --print-config` prints them with their
// documentation, type, range and default.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/calibration/raytrix_calibration.h"
#include "nirtrack/common/cli.h"
#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/depth/virtual_depth.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::depth {

// depth.mode: every lens, or only lenses near the tracker's requests.
enum class DepthMode { kDense, kTargeted };
// depth.noise.model: the pixel noise the matching cost is corrected for.
enum class NoiseModel { kOff, kDescription, kAuto };
inline const char* to_string(DepthMode m) {
    return m == DepthMode::kDense ? "dense" : "targeted";
}
inline const char* to_string(NoiseModel m) {
    return m == NoiseModel::kOff ? "off" : m == NoiseModel::kDescription ? "description" : "auto";
}

struct DepthOptions {
    std::string raw_topic = "plenoptic/raw";
    std::string description_file;
    bool calibration_topic = true;
    DepthMode mode = DepthMode::kDense;
    double scale = 0.5;
    int threads = 2;
    int queue = 2;
    double max_ring_pitches = 1.8;
    std::string backend = "auto";
    bool total_focus = true;
    double total_focus_scale = 0.5;
    int total_focus_every = 5;
    double request_margin_px = 12.0;
    double request_max_age_ms = 1000.0;
    bool range_from_description = true;
    calibration::RaytrixCameraOptions raytrix;
    int raytrix_sensor_width_px = 0, raytrix_sensor_height_px = 0;
    MatchParams match;
    NoiseModel noise_model = NoiseModel::kOff;
    msg::SensorNoise noise_override;  // dn_per_e > 0: replaces the description's
    int average_still = 1;
    double average_still_ratio = 2.0;

    void declare(ConfigSchema& s);
    Status validate() const;
    // The command line's shortcuts for keys (--mode, --description).
    static void add_arguments(ArgParser& args, std::vector<std::string>& assignments);
};

}  // namespace nirtrack::depth
