#include "nirtrack/geometry/rigid.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::geometry {

Transform look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
    const Eigen::Vector3d z = (target - eye).normalized();  // forward
    Eigen::Vector3d x = z.cross(up);                        // right = forward x up... (y down)
    if (x.norm() < 1e-9) x = z.unitOrthogonal();
    x.normalize();
    const Eigen::Vector3d y = z.cross(x);  // down
    Transform t = Transform::Identity();
    t.linear().col(0) = x;
    t.linear().col(1) = y;
    t.linear().col(2) = z;
    t.translation() = eye;
    return t;
}

Transform rotation(const Eigen::Vector3d& axis, double angle_rad) {
    Transform t = Transform::Identity();
    t.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
    return t;
}

Transform translation(const Eigen::Vector3d& t_mm) {
    Transform t = Transform::Identity();
    t.translation() = t_mm;
    return t;
}

double rotation_angle_between(const Transform& a, const Transform& b) {
    const Eigen::Matrix3d r = a.linear().transpose() * b.linear();
    const double c = std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c);
}

}  // namespace nirtrack::geometry
