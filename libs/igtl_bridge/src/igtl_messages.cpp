#include "nirtrack/igtl_bridge/igtl_messages.h"

#include <igtlPointMessage.h>
#include <igtlTransformMessage.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>

namespace nirtrack::igtl_bridge {
namespace {

constexpr size_t kMaxDeviceName = 20;  // OpenIGTLink v2 header: 20 bytes

igtl::TimeStamp::Pointer stamp_of(int64_t stamp_ns) {
    igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
    ts->SetTimeInNanoseconds(static_cast<igtlUint64>(stamp_ns > 0 ? stamp_ns : 0));
    return ts;
}

template <class M>
Encoded packed(typename M::Pointer& m, const char* type, const std::string& device) {
    m->Pack();
    Encoded e;
    e.type = type;
    e.device = device;
    e.bytes.assign(static_cast<const char*>(m->GetPackPointer()), static_cast<size_t>(m->GetPackSize()));
    return e;
}

Encoded transform(const std::string& device, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                  int64_t stamp_ns) {
    igtl::TransformMessage::Pointer m = igtl::TransformMessage::New();
    m->SetDeviceName(device.c_str());
    igtl::Matrix4x4 T;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) T[r][c] = static_cast<float>(R(r, c));
        T[r][3] = static_cast<float>(t(r));
    }
    T[3][0] = T[3][1] = T[3][2] = 0;
    T[3][3] = 1;
    m->SetMatrix(T);
    igtl::TimeStamp::Pointer ts = stamp_of(stamp_ns);
    m->SetTimeStamp(ts);
    return packed<igtl::TransformMessage>(m, "TRANSFORM", device);
}

bool measured_3d(const msg::Marker& m) {
    return m.state() == msg::MARKER_TRACKING &&
           (m.depth_source() == msg::DEPTH_FULL_3D || m.depth_source() == msg::DEPTH_HYBRID);
}

}  // namespace

std::string device_name(const std::string& name) {
    return name.size() > kMaxDeviceName ? name.substr(0, kMaxDeviceName) : name;
}

std::string reference_name(const std::string& frame) {
    std::string r = frame;
    if (!r.empty()) r[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(r[0])));
    return r;
}

std::vector<Encoded> encode_markers(const msg::MarkerArray& a, const BridgeOptions& o) {
    std::vector<Encoded> out;
    const bool base = o.frame == "base";
    const std::string reference = base ? reference_name(a.base_frame().to_string()) : o.camera_reference;
    // The time the positions are for: the exposure, or where the tracker predicted them to.
    const int64_t stamp = a.predicted_stamp_ns() != 0 ? a.predicted_stamp_ns() : a.header().stamp_ns();
    igtl::PointMessage::Pointer points = igtl::PointMessage::New();
    int n_points = 0;
    for (const msg::Marker& m : a.markers()) {
        if (!measured_3d(m) || (base && !m.base_valid())) continue;
        const msg::Vector3& p = base ? m.position_base_mm() : m.position_nir_mm();
        const Eigen::Vector3d t(p.x(), p.y(), p.z());
        if (!t.allFinite()) continue;  // never sent: a receiver would move to NaN
        const std::string marker = "Marker" + std::to_string(m.id());
        out.push_back(
            transform(device_name(marker + "To" + reference), Eigen::Matrix3d::Identity(), t, stamp));
        if (!o.points_device.empty()) {
            igtl::PointElement::Pointer e = igtl::PointElement::New();
            e->SetName(marker.c_str());
            e->SetGroupName("NIRF");
            e->SetRGBA(0, 255, 0, 255);
            e->SetPosition(static_cast<float>(t.x()), static_cast<float>(t.y()), static_cast<float>(t.z()));
            e->SetRadius(1.25f);
            e->SetOwner(reference.c_str());
            points->AddPointElement(e);
            ++n_points;
        }
    }
    if (!o.points_device.empty() && n_points > 0) {
        const std::string device = device_name(o.points_device);
        points->SetDeviceName(device.c_str());
        igtl::TimeStamp::Pointer ts = stamp_of(stamp);
        points->SetTimeStamp(ts);
        out.push_back(packed<igtl::PointMessage>(points, "POINT", device));
    }
    return out;
}

std::vector<Encoded> encode_tools(const msg::ToolPoseArray& a, const BridgeOptions& o) {
    std::vector<Encoded> out;
    if (!o.tools) return out;
    for (const msg::ToolPose& tp : a.tools()) {
        if (!tp.valid()) continue;
        const auto& q = tp.pose().rotation();
        const auto& tr = tp.pose().translation_mm();
        const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
        const Eigen::Vector3d t(tr.x(), tr.y(), tr.z());
        if (!t.allFinite() || !(std::abs(quat.norm() - 1.0) < 1e-3)) continue;
        const std::string parent = tp.pose().parent_frame().to_string();
        const std::string reference =
            parent == "nir" || parent.empty() ? o.camera_reference : reference_name(parent);
        std::string tool = tp.tool().to_string();
        if (!tool.empty()) tool[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(tool[0])));
        out.push_back(transform(device_name(tool + "To" + reference), quat.normalized().toRotationMatrix(), t,
                                a.header().stamp_ns()));
    }
    return out;
}

}  // namespace nirtrack::igtl_bridge
