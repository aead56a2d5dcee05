#include "nirtrack/sim/bench_outputs.h"

#include <iomanip>
#include <sstream>

#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/geometry/msg_conversions.h"
#include "nirtrack/sim/plenoptic_renderer.h"

namespace nirtrack::sim {

msg::PlenopticDescription plenoptic_description(const Rig& rig, const ScenarioOptions* scenario) {
    const auto& g = rig.plenoptic;
    msg::PlenopticDescription d = calibration::describe_plenoptic_geometry(g, "plenoptic");
    for (uint32_t t = 0; t < 3; ++t) {
        msg::MicroLensType type;
        type.type_index(t);
        type.focal_length_mm(g.lens_focal_mm[t]);
        // Thin-lens sharp range of each type around its focus (informative).
        const double v_focus = 1.0 / (1.0 - g.mla_to_sensor_mm / g.lens_focal_mm[t]);
        type.virtual_depth_min(std::abs(v_focus) * 0.6);
        type.virtual_depth_max(std::abs(v_focus) * 1.6);
        d.lens_types().push_back(type);
    }
    d.metric().valid_z_min_mm(185.0);
    d.metric().valid_z_max_mm(215.0);
    if (scenario && scenario->plenoptic_noise) {
        d.sensor_noise().dn_per_e(PlenopticRenderer::kDnPerElectron);
        d.sensor_noise().reference_gain(PlenopticRenderer::kReferenceGain);
        d.sensor_noise().read_noise_e(scenario->read_noise_e);
    }
    return d;
}

namespace {
void write_matrix(std::ostringstream& o, const std::string& name, const Transform& t) {
    o << name << ": [";
    const Eigen::Matrix4d m = t.matrix();
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) o << m(r, c) << (r == 3 && c == 3 ? "" : ", ");
    }
    o << "]\n";
}
}  // namespace

std::string truth_yaml(const Rig& rig, const ScenarioOptions& s) {
    std::ostringstream o;
    o << std::setprecision(15);
    o << "# True bench parameters (nirtrack-sim). Only tests and evaluation may read this file.\n";
    o << "seed: " << s.seed << "\n";
    o << "nir:\n  width_px: " << rig.nir.width_px << "\n  height_px: " << rig.nir.height_px
      << "\n  fx_px: " << rig.nir.fx_px << "\n  fy_px: " << rig.nir.fy_px << "\n  cx_px: " << rig.nir.cx_px
      << "\n  cy_px: " << rig.nir.cy_px << "\n  distortion_plumb_bob: [" << rig.nir.k1 << ", " << rig.nir.k2
      << ", " << rig.nir.p1 << ", " << rig.nir.p2 << ", " << rig.nir.k3 << "]\n";
    write_matrix(o, "world_T_nir", rig.world_T_nir);
    write_matrix(o, "world_T_plenoptic", rig.world_T_plenoptic);
    write_matrix(o, "nir_T_plenoptic", rig.world_T_nir.inverse() * rig.world_T_plenoptic);
    RobotModel robot;
    robot_model(s, robot);
    write_matrix(o, "flange_T_fixture", robot.flange_T_fixture);
    o << "robot_latency_ms: " << 1e3 * robot.latency_s
      << "\nrobot_clock_offset_ms: " << 1e3 * robot.clock_offset_s << "\n";
    return o.str();
}

msg::CameraCalibration bench_nir_calibration(const Rig& rig) {
    msg::CameraCalibration c;
    c.header().stamp_ns(realtime_ns());
    c.header().frame_id("nir");
    c.camera("nir");
    c.width_px(static_cast<uint32_t>(rig.nir.width_px));
    c.height_px(static_cast<uint32_t>(rig.nir.height_px));
    c.fx_px(rig.nir.fx_px);
    c.fy_px(rig.nir.fy_px);
    c.cx_px(rig.nir.cx_px);
    c.cy_px(rig.nir.cy_px);
    c.distortion_model("plumb_bob");
    c.distortion({rig.nir.k1, rig.nir.k2, rig.nir.p1, rig.nir.p2, rig.nir.k3});
    c.version("bench-truth");
    return c;
}

namespace {
msg::Registration registration(const std::string& name, const Transform& t, const std::string& parent,
                               const std::string& child) {
    msg::Registration r;
    r.header().stamp_ns(realtime_ns());
    r.header().frame_id(parent);
    r.name(name);
    r.transform(geometry::to_msg(t, parent, child));
    r.version("bench-truth");
    return r;
}
}  // namespace

std::vector<msg::Registration> bench_registrations(const Rig& rig) {
    return {registration("nir_T_plenoptic", rig.world_T_nir.inverse() * rig.world_T_plenoptic, "nir",
                         "plenoptic"),
            registration("world_T_nir", rig.world_T_nir, "world", "nir")};
}

Status write_bench_calibration(const std::string& dir, const Rig& rig, const ScenarioOptions& scenario) {
    if (Status st =
            calibration::write_camera_calibration(dir + "/calibration/nir.yaml", bench_nir_calibration(rig));
        !st) {
        return st;
    }
    for (const msg::Registration& r : bench_registrations(rig)) {
        if (Status st =
                calibration::write_registration(dir + "/calibration/" + r.name().to_string() + ".yaml", r);
            !st) {
            return st;
        }
    }
    // Realistic: the fixture's true offset on the robot's flange, as the robot workflow would write it
    // (for an evaluation with the bench's true calibration: nirtrack-eval --flange-offset).
    if (RobotModel robot; realistic(scenario) && robot_model(scenario, robot)) {
        if (Status st = calibration::write_registration(
                dir + "/calibration/flange_T_fixture.yaml",
                registration("flange_T_fixture", robot.flange_T_fixture, "flange", "fixture"));
            !st)
            return st;
    }
    if (scenario.scene_kind != "tool") return Status::ok();
    std::ostringstream o;
    o << "# Marker layout of the bench's fixture (tool frame, mm; written by nirtrack-sim): the nominal "
         "one.\n"
         "tools:\n  - name: fixture\n    match: auto\n    max_fit_rms_mm: 2.0\n";
    // Realistic: the markers are placed by hand within a tolerance (realism.marker_position_tolerance_mm),
    // which the fixture's drawing states; where each one went is not written.
    if (realistic(scenario) && scenario.realism.marker_position_tolerance_mm > 0)
        o << "    layout_tolerance_mm: " << scenario.realism.marker_position_tolerance_mm << "\n";
    o << "    markers:\n";
    for (const Eigen::Vector2d& p : marker_layout(scenario)) {
        o << "      - {position_mm: [" << p.x() << ", " << p.y() << ", 0]}\n";
    }
    return write_text_file(dir + "/fixture.yaml", o.str());
}

}  // namespace nirtrack::sim
