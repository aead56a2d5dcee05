#include "nirtrack/sim/scenario.h"

#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {

void ScenarioOptions::declare(ConfigSchema& s) {
    s.add("scenario.seed", &seed, "seed of every random process (noise, textures); same seed, same run", 0,
          INT64_MAX);
    s.add("scenario.preset", &preset,
          "realistic: 6-DoF motion, motion blur, the NIR sensor's fixed pattern, dark current, row noise and "
          "full well, vignetting, depth of field and a lens outside the plumb-bob model, markers as built, "
          "flickering operating lights (realism.*, docs/simulation.md); ideal: the first bench, without any "
          "of these, for A/B comparisons",
          {"realistic", "ideal"});
    realism.declare(s);
    s.add("scene.kind", &scene_kind, "rigid tool fixture or deforming tissue patch", {"tool", "tissue"});
    s.add("scene.marker_count", &marker_count, "NIRF markers on the fixture / patch", 1, 64);
    s.add("scene.marker_radius_mm", &marker_radius_mm, "marker dome radius, mm", 0.3, 5.0);
    s.add("scene.marker_spacing_mm", &marker_spacing_mm, "marker grid spacing, mm (paper: >= 5)", 3.0, 30.0);
    s.add("scene.marker_age_days", &marker_age_days, "marker age; brightness x 0.74^(days/7)", 0.0, 60.0);
    s.add("scene.tissue_bulge_mm", &tissue_bulge_mm, "tissue: amplitude of the surface deformation, mm", 0.0,
          10.0);
    s.add("scene.tissue_bulge_period_s", &tissue_bulge_period_s, "tissue: deformation period, s", 0.2, 60.0);
    s.add("motion.path", &motion_path, "motion of the fixture / patch",
          {"static", "paper", "circle", "breathing", "cardiac"});
    s.add("motion.speed_mm_s", &speed_mm_s, "path speed (paper, circle), mm/s", 0.0, 500.0);
    s.add("motion.circle_radius_mm", &circle_radius_mm, "circle radius, mm", 1.0, 25.0);
    s.add("motion.periodic_amplitude_mm", &periodic_amplitude_mm,
          "breathing / cardiac peak-to-peak amplitude, mm", 0.0, 30.0);
    s.add("motion.breathing_period_s", &breathing_period_s, "breathing period, s", 1.0, 20.0);
    s.add("motion.cardiac_period_s", &cardiac_period_s, "cardiac period, s", 0.3, 3.0);
    s.add("occlusion.kind", &occlusion_kind,
          "what covers the markers: a blood film or a tissue layer over the whole view, an instrument shaft "
          "that "
          "crosses it (tool_pass), a blood splash on the surface (splash) or a fold of tissue over it "
          "(fold), for a while",
          {"none", "blood", "tissue", "tool_pass", "splash", "fold"});
    s.add("occlusion.blood_transmission", &blood_transmission, "NIR transmission of the blood film", 0.0,
          1.0);
    s.add("occlusion.blood_blur_mm", &blood_blur_mm, "blood scatter blur sigma, mm", 0.0, 5.0);
    s.add("occlusion.tissue_transmission", &tissue_transmission, "NIR transmission of 1.3 mm tissue", 0.0,
          1.0);
    s.add("occlusion.tissue_blur_mm", &tissue_blur_mm, "tissue scatter blur sigma, mm", 0.0, 5.0);
    s.add("occlusion.tool_pass_start_s", &tool_pass_start_s, "tool_pass: time the shaft starts to cross, s",
          0.0, 1e6);
    s.add("occlusion.tool_pass_speed_mm_s", &tool_pass_speed_mm_s, "tool_pass: shaft speed, mm/s", 0.1,
          500.0);
    s.add("occlusion.tool_shaft_radius_mm", &tool_shaft_radius_mm, "tool_pass: shaft radius, mm", 0.5, 10.0);
    s.add("occlusion.tool_pass_angle_deg", &tool_pass_angle_deg,
          "tool_pass: shaft direction about the world z axis, degrees (0: along y, crossing along +x; 180: "
          "crossing "
          "along -x)",
          -360.0, 360.0);
    s.add("occlusion.tool_pass_height_mm", &tool_pass_height_mm,
          "tool_pass: shaft axis above the markers, mm", 1.0, 200.0);
    s.add("occlusion.start_s", &occlusion_start_s, "splash, fold: when it comes, s", 0.0, 1e6);
    s.add("occlusion.duration_s", &occlusion_duration_s,
          "splash, fold: how long it covers, s (a splash is then washed off over 0.5 s; a fold goes back)",
          0.0, 1e6);
    s.add("occlusion.splash_x_mm", &splash_x_mm, "splash: centre on the fixture / patch (its frame), x, mm",
          -100.0, 100.0);
    s.add("occlusion.splash_y_mm", &splash_y_mm, "splash: ... y, mm", -100.0, 100.0);
    s.add("occlusion.splash_radius_mm", &splash_radius_mm, "splash: radius, mm", 0.5, 50.0);
    s.add("occlusion.splash_thickness_mm", &splash_thickness_mm,
          "splash: thickness of whole blood, mm; NIR transmission exp(-2 mu_eff d), excitation in and "
          "emission out, "
          "mu_eff = 1.65 / mm at 804 nm",
          0.0, 10.0);
    s.add("occlusion.fold_angle_deg", &fold_angle_deg,
          "fold: the direction (fixture / patch frame, about its z) in which the flap's edge comes over it, "
          "degrees",
          -360.0, 360.0);
    s.add("occlusion.fold_reach_mm", &fold_reach_mm,
          "fold: how far past the fixture's centre the edge comes, mm (negative: short of it)", -50.0, 50.0);
    s.add("occlusion.fold_speed_mm_s", &fold_speed_mm_s, "fold: speed of its edge, coming and going, mm/s",
          1.0, 1000.0);
    s.add("occlusion.fold_thickness_mm", &fold_thickness_mm,
          "fold: thickness of the flap (muscle), mm; NIR transmission exp(-2 mu_eff d), mu_eff = 0.29 / mm",
          0.0, 30.0);
    s.add("board.enabled", &board_enabled, "show the 11 x 10 checkerboard (5 mm squares)");
    s.add("board.poses", &board_poses,
          "board poses 'x y z rx ry rz' (mm, degrees, world), cycled; '... hold S': this pose for S seconds "
          "instead of pose_period_s");
    s.add("board.pose_period_s", &board_pose_period_s,
          "time per board pose (unless it has its own 'hold S'), s", 0.05, 3600.0);
    s.add("board.speckle", &board_speckle,
          "speckle in the white squares (0..1 of their albedo), in an ink the plenoptic camera sees and the "
          "NIR camera "
          "does not (texture for the metric depth calibration)",
          0.0, 1.0);
    s.add("nir.rate_hz", &nir_rate_hz, "NIR frame rate, Hz", 1.0, 200.0);
    s.add("nir.exposure_us", &nir_exposure_us, "initial exposure, us (paper: 50,000)", 10.0, 1e6);
    s.add("nir.gain", &nir_gain, "initial raw gain (paper: 40)", 0.0, 480.0);
    s.add("nir.focal_mm", &nir_focal_mm, "lens focal length, mm", 4.0, 100.0);
    s.add("nir.pixel_mm", &nir_pixel_mm, "pixel pitch, mm (CMV2000: 0.0055)", 0.001, 0.05);
    s.add("nir.k1", &nir_k1, "radial distortion k1", -1.0, 1.0);
    s.add("nir.k2", &nir_k2, "radial distortion k2", -1.0, 1.0);
    s.add("nir.p1", &nir_p1, "tangential distortion p1", -0.1, 0.1);
    s.add("nir.p2", &nir_p2, "tangential distortion p2", -0.1, 0.1);
    s.add("nir.noise", &nir_noise, "shot and read noise on NIR frames");
    s.add("nir.read_noise_e", &read_noise_e, "read noise, electrons rms", 0.0, 100.0);
    s.add("nir.dn_per_e_at_gain_40", &dn_per_e_at_gain_40, "conversion gain at raw gain 40, DN per electron",
          0.001, 10.0);
    s.add("nir.marker_peak_dn", &marker_peak_dn, "fresh marker peak at 50,000 us / gain 40, DN", 1.0, 1000.0);
    s.add("nir.background_dn", &background_dn, "tissue background mean at 50,000 us / gain 40, DN", 0.0,
          255.0);
    s.add("plenoptic.preset", &plenoptic_preset, "sensor preset", {"bench", "full"});
    s.add("plenoptic.rate_hz", &plenoptic_rate_hz, "plenoptic frame rate, Hz (R12: 5)", 0.1, 30.0);
    s.add("plenoptic.exposure_us", &plenoptic_exposure_us, "initial exposure, us", 10.0, 1e6);
    s.add("plenoptic.gain", &plenoptic_gain, "initial raw gain", 0.0, 480.0);
    s.add("plenoptic.noise", &plenoptic_noise, "shot and read noise on raw frames");
    s.add("clock.trigger_sync", &trigger_sync, "plenoptic frames coincide with every k-th NIR frame");
    s.add("clock.speed_factor", &speed_factor, "simulation time per wall time (< 1: slower than real time)",
          0.01, 10.0);
    s.add("clock.duration_s", &duration_s, "simulated duration, s (0: until stopped)", 0.0, 1e7);
}

Status ScenarioOptions::validate() const {
    if (marker_spacing_mm < 2.0 * marker_radius_mm + 0.5) {
        return Status::error("scene.marker_spacing_mm " + std::to_string(marker_spacing_mm) +
                             " is too small for markers of radius " + std::to_string(marker_radius_mm) +
                             " mm");
    }
    if (RobotModel unused; !robot_model(*this, unused)) {
        return Status::error("realism.robot_flange_T_fixture: '" + realism.robot_flange_T_fixture +
                             "' is not 'x y z rx ry rz' (mm, degrees)");
    }
    if (board_enabled && board_poses.empty()) {
        return Status::error("board.enabled is true but board.poses is empty");
    }
    return Status::ok();
}

}  // namespace nirtrack::sim
