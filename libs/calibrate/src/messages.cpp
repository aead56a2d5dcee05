#include "nirtrack/calibrate/messages.h"

#include <iomanip>
#include <sstream>

#include "nirtrack/common/clock.h"
#include "nirtrack/geometry/msg_conversions.h"

namespace nirtrack::calibrate {

msg::CameraCalibration to_message(const std::string& camera, const CameraModel& m,
                                  const std::string& version) {
    msg::CameraCalibration c;
    c.camera(camera);
    c.header().frame_id(camera);
    c.header().stamp_ns(realtime_ns());
    c.width_px(static_cast<uint32_t>(m.width));
    c.height_px(static_cast<uint32_t>(m.height));
    c.fx_px(m.fx);
    c.fy_px(m.fy);
    c.cx_px(m.cx);
    c.cy_px(m.cy);
    c.skew(0);
    c.distortion_model("plumb_bob");
    for (double d : m.distortion) c.distortion().push_back(d);
    c.reprojection_rms_px(m.rms_px);
    c.view_count(static_cast<uint32_t>(m.views));
    c.version(version);
    return c;
}

CameraModel from_message(const msg::CameraCalibration& c) {
    CameraModel m;
    m.width = static_cast<int>(c.width_px());
    m.height = static_cast<int>(c.height_px());
    m.fx = c.fx_px();
    m.fy = c.fy_px();
    m.cx = c.cx_px();
    m.cy = c.cy_px();
    for (size_t k = 0; k < 5 && k < c.distortion().size(); ++k) m.distortion[k] = c.distortion()[k];
    m.rms_px = c.reprojection_rms_px();
    m.views = static_cast<int>(c.view_count());
    return m;
}

msg::Registration to_registration(const std::string& parent, const std::string& child,
                                  const Eigen::Isometry3d& t, double rms_mm, double rms_rad, int views) {
    msg::Registration r;
    r.name(parent + "_T_" + child);
    r.header().frame_id(parent);
    r.header().stamp_ns(realtime_ns());
    r.transform(geometry::to_msg(t, parent, child));
    r.residual_rms_mm(rms_mm);
    r.residual_rms_rad(rms_rad);
    r.view_count(static_cast<uint32_t>(views));
    return r;
}

CameraModel resized(const CameraModel& m, double factor, int width, int height) {
    CameraModel r = m;
    r.width = width;
    r.height = height;
    r.fx = m.fx * factor;
    r.fy = m.fy * factor;
    r.cx = (m.cx + 0.5) * factor - 0.5;
    r.cy = (m.cy + 0.5) * factor - 0.5;
    r.rms_px = m.rms_px * factor;
    return r;
}

std::string fmt(double v, int precision) {
    std::ostringstream o;
    o << std::setprecision(precision) << v;
    return o.str();
}

}  // namespace nirtrack::calibrate
