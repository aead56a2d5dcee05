// Rigid transforms with the project's naming: parent_T_child maps child
// coordinates to parent coordinates (p_parent = parent_T_child * p_child).
#pragma once

#include <Eigen/Geometry>

namespace nirtrack::geometry {

using Transform = Eigen::Isometry3d;

// A camera pose looking from `eye` at `target`, optical frame (x right,
// y down, z forward) with image "up" as close to `up` as possible.
// Returns world_T_camera.
Transform look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up);

// Rotation about an axis (unit), angle in radians.
Transform rotation(const Eigen::Vector3d& axis, double angle_rad);
Transform translation(const Eigen::Vector3d& t_mm);

// Angle of the rotation R_a^T R_b, radians.
double rotation_angle_between(const Transform& a, const Transform& b);

}  // namespace nirtrack::geometry
