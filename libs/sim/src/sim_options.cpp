#include "nirtrack/sim/sim_options.h"

#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {

void SimOptions::declare(ConfigSchema& s) {
    scenario.declare(s);
    s.add("sim.gige_cameras", &gige_cameras, "cameras served over GigE Vision: nir, plenoptic (empty: none)");
    s.add("sim.nir_address", &nir_address, "loopback address of the NIR camera");
    s.add("sim.plenoptic_address", &plenoptic_address, "loopback address of the plenoptic camera");
    s.add("sim.nir_serial", &nir_serial, "serial number of the NIR camera (device id Aravis-Fake-<serial>)");
    s.add("sim.plenoptic_serial", &plenoptic_serial, "serial number of the plenoptic camera");
    s.add("sim.plenoptic_still", &plenoptic_still,
          "serve this image (PGM, PNG, TIFF; grey or colour, made grey) as every frame of the plenoptic "
          "camera instead "
          "of rendering the bench -- a real camera's raw image (docs/depth.md); plenoptic/description is "
          "then not "
          "published: give the depth service that camera's own description");
    s.add("sim.publish_frames", &publish_frames,
          "also publish frames straight on nir/image and plenoptic/raw");
    s.add("sim.references", &references, "publish sim/robot, sim/optical_tracker, sim/ground_truth");
    s.add("sim.output_dir", &output_dir, "where plenoptic_description.yaml and truth.yaml are written");
    s.add("sim.raw_snapshot", &raw_snapshot,
          "also write plenoptic_raw.pgm and plenoptic_raw_depth.pgm (raw frame at t = 0 and its true z, "
          "0.01 mm)");
    s.add("sim.robot_rate_hz", &robot_rate_hz, "robot reference rate, Hz (paper: 100)", 1.0, 1000.0);
    s.add("sim.robot_noise_mm", &robot_noise_mm, "robot repeatability, mm rms (paper: 0.05)", 0.0, 5.0);
    s.add("sim.tracker_rate_hz", &tracker_rate_hz, "optical tracker rate, Hz (paper: 60)", 1.0, 1000.0);
    s.add("sim.tracker_rms_mm", &tracker_rms_mm, "optical tracker accuracy, mm rms (paper: 0.35)", 0.0, 5.0);
    s.add("sim.oracle_depth", &oracle_depth,
          "publish the true depth on plenoptic/depth at the plenoptic rate (stand-in for nirtrack-depth)");
    s.add("sim.oracle_depth_delay_ms", &oracle_depth_delay_ms,
          "oracle depth: published this long after its exposure (emulated computation)", 0.0, 5000.0);
    s.add("sim.oracle_depth_noise_mm", &oracle_depth_noise_mm, "oracle depth: Gaussian noise per pixel, mm",
          0.0, 10.0);
    s.add("sim.oracle_depth_scale", &oracle_depth_scale,
          "oracle depth: grid size relative to the virtual image", 0.05, 1.0);
}

Status SimOptions::validate() const {
    if (Status st = scenario.validate(); !st) return st;
    for (const auto& c : gige_cameras) {
        if (c != "nir" && c != "plenoptic") {
            return Status::error("sim.gige_cameras: unknown camera '" + c + "' (nir, plenoptic)");
        }
    }
    for (const auto& p : scenario.board_poses) {
        Transform t;
        if (!parse_pose(p, t))
            return Status::error("board.poses: '" + p +
                                 "' is not 'x y z rx ry rz' (optionally + 'hold S', S > 0 seconds)");
    }
    return Status::ok();
}

}  // namespace nirtrack::sim
