// The bench scenario: what is in front of the cameras, how it moves, what
// covers it, and the cameras themselves. One scenario file per run (YAML,
// read through ConfigSchema like every config; docs/simulation.md lists the
// keys with the paper numbers they reproduce).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/sim/realism.h"

namespace nirtrack::sim {

struct ScenarioOptions {
    int64_t seed = 1;
    // "realistic": every model of realism.h on (the default); "ideal": the
    // first bench (translation only, no blur, shot and read noise only, exact
    // markers and lens), kept for A/B comparisons.
    std::string preset = "realistic";
    RealismOptions realism;

    // Scene (world frame = robot base).
    std::string scene_kind = "tool";  // "tool": rigid fixture; "tissue": deforming textured patch
    int marker_count = 4;             // 1..64
    double marker_radius_mm = 1.25;   // dome radius (2.5 mm markers)
    double marker_spacing_mm = 8.0;   // grid spacing on the fixture / patch (>= 5 mm, paper)
    double marker_age_days = 0.0;     // brightness decays 26 % per 7 days (seed paper Fig. 7)
    double tissue_bulge_mm = 1.5;     // tissue: amplitude of the smooth surface deformation
    double tissue_bulge_period_s = 4.0;

    // Motion of the fixture / patch.
    std::string motion_path = "paper";  // static, paper, circle, breathing, cardiac
    double speed_mm_s = 1.0;            // paper / circle path speed
    double circle_radius_mm = 15.0;
    double periodic_amplitude_mm = 10.0;  // breathing / cardiac peak-to-peak along the plenoptic z axis
    double breathing_period_s = 4.0;
    double cardiac_period_s = 0.8;

    // Occlusion.
    std::string occlusion_kind = "none";  // none, blood, tissue, tool_pass, splash, fold
    double blood_transmission = 0.85;     // NIR transmission of the blood film (also attenuates background)
    double blood_blur_mm = 0.15;          // scatter blur (Gaussian sigma, mm)
    double tissue_transmission = 0.70;    // 1.3 mm porcine bowel
    double tissue_blur_mm = 0.45;
    double tool_pass_start_s = 2.0;  // tool_pass: when the shaft starts crossing
    double tool_pass_speed_mm_s = 20.0;
    double tool_shaft_radius_mm = 4.0;
    double tool_pass_angle_deg =
        0.0;  // shaft direction about the world z axis (0: along y, crossing along +x)
    double tool_pass_height_mm = 25.0;  // shaft axis above the markers
    // splash / fold: an event that covers part of the fixture or patch for a while.
    double occlusion_start_s = 2.0;
    double occlusion_duration_s = 1.0;  // covered this long (splash: then washed off over 0.5 s)
    double splash_x_mm = 0.0;           // splash centre on the fixture / patch (its frame)
    double splash_y_mm = 0.0;
    double splash_radius_mm = 6.0;
    double splash_thickness_mm = 1.0;  // of whole blood: transmission exp(-2 mu_eff d)
    double fold_angle_deg = 0.0;       // fold: the direction (fixture frame) the flap's edge moves in
    double fold_reach_mm = 0.0;        // ... how far past the fixture's centre the edge comes
    double fold_speed_mm_s = 40.0;     // ... how fast it comes and goes
    double fold_thickness_mm = 4.0;    // ... of tissue (muscle): transmission exp(-2 mu_eff d)

    // Calibration board (5 mm squares, 11 x 10).
    bool board_enabled = false;
    std::vector<std::string>
        board_poses;  // "x y z rx ry rz [hold S]" (mm, degrees, world), each pose_period (or S s)
    double board_pose_period_s = 1.0;
    double board_speckle =
        0.0;  // 0..1: speckle printed in the white squares, seen by the plenoptic camera only

    // NIR camera (Basler acA2000-50gmNIR class).
    double nir_rate_hz = 20.0;
    double nir_exposure_us = 50000.0;
    double nir_gain = 40.0;
    double nir_focal_mm = 16.0;
    double nir_pixel_mm = 0.0055;
    double nir_k1 = -0.08, nir_k2 = 0.02, nir_p1 = 0.0004, nir_p2 = -0.0003;
    bool nir_noise = true;
    double read_noise_e = 8.0;
    double dn_per_e_at_gain_40 = 0.1;  // conversion gain at the paper's gain 40
    double marker_peak_dn = 235.0;     // fresh marker peak at 50,000 us / gain 40 (paper: >= 165)
    double background_dn = 45.0;       // tissue background mean at the same settings (paper: < 100)

    // Plenoptic camera (Raytrix R12 class).
    std::string plenoptic_preset = "bench";  // bench (real time here) or full (4080 x 3068)
    double plenoptic_rate_hz = 5.0;
    double plenoptic_exposure_us = 20000.0;
    double plenoptic_gain = 10.0;
    bool plenoptic_noise = true;
    bool trigger_sync = true;  // every 4th NIR frame coincides with a plenoptic frame

    // Clock.
    double speed_factor = 1.0;  // < 1: slower than real time
    double duration_s = 0.0;    // 0: until stopped

    void declare(ConfigSchema& schema);
    Status validate() const;
};

}  // namespace nirtrack::sim
