#include "nirtrack/calibrate/robot_workflow.h"

#include <algorithm>

#include "nirtrack/calibrate/messages.h"
#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/geometry/msg_conversions.h"

namespace nirtrack::calibrate {

Result<tool::ToolDefinition> load_robot_tool(const CalibrateOptions& o) {
    auto tools = tool::load_tool_definitions(o.fixture_file);
    if (!tools) return Result<tool::ToolDefinition>(tools.status());
    for (const auto& t : *tools) {
        if (o.robot_tool.empty() || t.name == o.robot_tool) return Result<tool::ToolDefinition>(t);
    }
    return Result<tool::ToolDefinition>::error(o.fixture_file + ": no tool '" + o.robot_tool + "'");
}

Result<RobotSetup> prepare_robot(const CalibrateOptions& o, const LoadedCalibration& current) {
    RobotSetup setup;
    for (const auto& c : current.cameras) {
        if (c.camera() == "nir") setup.nir = from_message(c);
    }
    if (!setup.nir && o.robot_method == "reprojection") {
        return Result<RobotSetup>::error("robot.method reprojection needs the NIR intrinsics in " + o.dir +
                                         "/current/nir.yaml (run the board workflow first)");
    }
    auto tool = load_robot_tool(o);
    if (!tool) return Result<RobotSetup>(tool.status());
    setup.tool = std::move(*tool);
    return Result<RobotSetup>(std::move(setup));
}

RobotCollection::RobotCollection(const CalibrateOptions& o, tool::ToolDefinition tool)
    : o_(o), tool_(std::move(tool)) {
    for (const auto& m : tool_.layout_mm) layout_centroid_ += m;
    layout_centroid_ /= static_cast<double>(std::max<size_t>(1, tool_.layout_mm.size()));
    for (const auto& m : tool_.layout_mm)
        layout_radius_ = std::max(layout_radius_, (m - layout_centroid_).norm());
    last_log_ = std::chrono::steady_clock::now();
}

void RobotCollection::add_robot(const msg::RobotPose& p) {
    std::lock_guard<std::mutex> lock(mutex_);
    robot_.push_back(p);
    while (robot_.size() > 1000) robot_.pop_front();
}

bool RobotCollection::add_markers(const msg::MarkerArray& m) {
    if (m.predicted_stamp_ns() != 0) {
        if (!refused_predicted_.exchange(true)) {
            log_error(
                "robot workflow: the tracker predicts its positions (track.predict_to_publish): they are "
                "not used; run the tracker with track.predict_to_publish=false while calibrating");
        }
        return false;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    markers_.push_back(m);
    while (markers_.size() > 40) markers_.pop_front();
    return true;
}

void RobotCollection::add_tools(const msg::ToolPoseArray& t) {
    std::lock_guard<std::mutex> lock(mutex_);
    tool_poses_.push_back(t);
    while (tool_poses_.size() > 40) tool_poses_.pop_front();
}

// base_T_tool at a stamp, interpolated between the robot samples around it.
std::optional<Eigen::Isometry3d> RobotCollection::robot_at(int64_t stamp) const {
    for (size_t k = 1; k < robot_.size(); ++k) {
        const int64_t t0 = robot_[k - 1].header().stamp_ns(), t1 = robot_[k].header().stamp_ns();
        if (t0 <= stamp && stamp <= t1 && t1 - t0 < 50'000'000) {
            const double a = t1 > t0 ? static_cast<double>(stamp - t0) / static_cast<double>(t1 - t0) : 0.0;
            const Eigen::Isometry3d A = geometry::from_msg(robot_[k - 1].base_T_tool()),
                                    B = geometry::from_msg(robot_[k].base_T_tool());
            Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
            r.linear() =
                Eigen::Quaterniond(A.linear()).slerp(a, Eigen::Quaterniond(B.linear())).toRotationMatrix();
            r.translation() = (1 - a) * A.translation() + a * B.translation();
            return r;
        }
    }
    return std::nullopt;
}

std::optional<msg::CalibrationProgress> RobotCollection::step() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& tp : tool_poses_) {
        const int64_t stamp = tp.header().stamp_ns();
        if (stamp <= done_stamp_) continue;
        const auto base = robot_at(stamp);
        if (!base) {
            if (!robot_.empty() && robot_.back().header().stamp_ns() < stamp)
                break;  // robot sample not here yet
            done_stamp_ = stamp;
            continue;
        }
        done_stamp_ = stamp;
        const msg::ToolPose* pose = nullptr;
        for (const auto& t : tp.tools()) {
            if (t.tool() == tool_.name && t.valid()) pose = &t;
        }
        if (!pose || pose->markers_used() < pose->markers_expected()) continue;
        const auto ma = std::find_if(markers_.begin(), markers_.end(), [&](const msg::MarkerArray& m) {
            return m.header().stamp_ns() == stamp;
        });
        if (ma == markers_.end()) continue;
        const Eigen::Isometry3d nir_T_tool = geometry::from_msg(pose->pose());
        if (last_position_ && (nir_T_tool.translation() - *last_position_).norm() < o_.robot_min_step_mm)
            continue;
        // The fixture's tracked markers (near its centre), whatever the tracker named them.
        FixtureSample fs;
        fs.base_T_tool = *base;
        fs.camera_T_fixture = nir_T_tool;
        fs.has_pose = true;
        fs.centroid_camera_mm = nir_T_tool * layout_centroid_;
        for (const auto& mk : ma->markers()) {
            if (mk.state() != msg::MARKER_TRACKING || mk.depth_source() == msg::DEPTH_NONE) continue;
            const Eigen::Vector3d p = geometry::from_msg(mk.position_nir_mm());
            if ((p - fs.centroid_camera_mm).norm() > layout_radius_ + 3.0) continue;
            fs.markers_camera_mm.push_back(p);
            fs.markers_pixel.emplace_back(mk.u_px(), mk.v_px());
        }
        if (fs.markers_camera_mm.size() < tool_.layout_mm.size()) continue;
        samples_.push_back(std::move(fs));
        last_position_ = nir_T_tool.translation();
    }
    while (!tool_poses_.empty() && tool_poses_.front().header().stamp_ns() <= done_stamp_)
        tool_poses_.pop_front();
    if (std::chrono::steady_clock::now() - last_log_ <= std::chrono::seconds(3)) return std::nullopt;
    last_log_ = std::chrono::steady_clock::now();
    const int poses = static_cast<int>(samples_.size());
    log_info("robot: " + std::to_string(poses) + "/" + std::to_string(o_.robot_samples) + " fixture poses" +
             (robot_.empty() ? "; no robot poses yet on " + o_.robot_topic : "") +
             (markers_.empty()
                  ? (refused_predicted_
                         ? "; the tracker's marker arrays are predicted (track.predict_to_publish): refused"
                         : "; no tracked markers yet")
                  : ""));
    msg::CalibrationProgress p;
    p.header().stamp_ns(realtime_ns());
    p.camera("robot");
    p.workflow("robot");
    p.state("collecting");
    p.views(static_cast<uint32_t>(poses));
    p.views_wanted(static_cast<uint32_t>(o_.robot_samples));
    p.advice(robot_.empty() ? "no robot poses on " + o_.robot_topic
                            : "move the fixture through the whole work volume");
    return p;
}

Result<RobotCalibration> solve_robot(const RobotCollection& c, const std::optional<CameraModel>& nir) {
    const CalibrateOptions& o = c.options();
    const bool reprojection = o.robot_method == "reprojection";
    if (reprojection && !nir) {
        return Result<RobotCalibration>::error(
            "robot.method reprojection needs the NIR intrinsics (run the board workflow first)");
    }
    const int poses = static_cast<int>(c.samples().size());
    RobotCalibration out;
    std::string hand_eye_note;
    if (o.robot_hand_eye) {
        auto he = register_robot_hand_eye(c.samples(), c.tool().layout_mm);
        if (!he) return Result<RobotCalibration>(he.status());
        if (he->offset_estimated) {
            out.summary = he->summary;
            out.registration =
                to_registration(o.base_frame, "nir", he->base_T_camera, he->residual_rms_mm, 0.0, poses);
            out.flange_T_fixture =
                to_registration("flange", "fixture", he->flange_T_fixture, he->residual_rms_mm, 0.0, poses);
            const Eigen::Vector3d t = he->flange_T_fixture.translation();
            out.quality = {
                {o.base_frame + "_T_nir.residual_rms_mm", fmt(he->residual_rms_mm)},
                {o.base_frame + "_T_nir.poses", std::to_string(poses)},
                {"flange_T_fixture.translation_mm", fmt(t.x()) + " " + fmt(t.y()) + " " + fmt(t.z())},
                {"flange_T_fixture.rotation_deg",
                 fmt(Eigen::AngleAxisd(he->flange_T_fixture.linear()).angle() * 180.0 / 3.14159265358979)},
                {"hand_eye.rotation_span_deg", fmt(he->rotation_span_deg)}};
            return Result<RobotCalibration>(std::move(out));
        }
        hand_eye_note = he->summary.substr(0, he->summary.find(';')) + "; ";
    }
    auto r = register_robot_fixture(c.samples(), c.tool().layout_mm, reprojection ? &*nir : nullptr);
    if (!r) return Result<RobotCalibration>(r.status());
    out.summary = hand_eye_note + r->summary;
    out.registration = to_registration(o.base_frame, "nir", r->base_T_camera, r->residual_rms_mm, 0.0, poses);
    out.quality = {{o.base_frame + "_T_nir.residual_rms_mm", fmt(r->residual_rms_mm)},
                   {o.base_frame + "_T_nir.umeyama_rms_mm", fmt(r->umeyama_rms_mm)},
                   {o.base_frame + "_T_nir.poses", std::to_string(poses)}};
    if (r->refined) out.quality[o.base_frame + "_T_nir.reprojection_rms_px"] = fmt(r->reprojection_rms_px);
    return Result<RobotCalibration>(std::move(out));
}

Status write_robot_calibration(const RobotCalibration& cal, const std::string& dir) {
    if (Status s = calibration::write_registration(dir + "/" + cal.registration.name().to_string() + ".yaml",
                                                   cal.registration);
        !s)
        return s;
    if (!cal.flange_T_fixture) return Status::ok();
    return calibration::write_registration(dir + "/" + cal.flange_T_fixture->name().to_string() + ".yaml",
                                           *cal.flange_T_fixture);
}

}  // namespace nirtrack::calibrate
