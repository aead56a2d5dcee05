// Conversions between Eigen geometry and the IDL message types.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "nirtrack/msg/common.h"

namespace nirtrack::geometry {

inline msg::Vector3 to_msg(const Eigen::Vector3d& v) {
    msg::Vector3 m;
    m.x(v.x());
    m.y(v.y());
    m.z(v.z());
    return m;
}

inline Eigen::Vector3d from_msg(const msg::Vector3& m) {
    return {m.x(), m.y(), m.z()};
}

// parent_T_child as a RigidTransform message.
inline msg::RigidTransform to_msg(const Eigen::Isometry3d& t, const std::string& parent,
                                  const std::string& child) {
    msg::RigidTransform m;
    m.parent_frame(parent);
    m.child_frame(child);
    m.translation_mm(to_msg(Eigen::Vector3d(t.translation())));
    const Eigen::Quaterniond q(t.linear());
    m.rotation().x(q.x());
    m.rotation().y(q.y());
    m.rotation().z(q.z());
    m.rotation().w(q.w());
    return m;
}

inline Eigen::Isometry3d from_msg(const msg::RigidTransform& m) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    const auto& r = m.rotation();
    t.linear() = Eigen::Quaterniond(r.w(), r.x(), r.y(), r.z()).normalized().toRotationMatrix();
    t.translation() = from_msg(m.translation_mm());
    return t;
}

}  // namespace nirtrack::geometry
