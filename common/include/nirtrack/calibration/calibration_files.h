// Calibration files: camera intrinsics and rigid registrations as OpenCV
// FileStorage YAML, the format the calibration service writes and every
// service reads (and the bench writes for its true parameters). The same
// checks run on files and on samples of the durable calibration topics, so a
// corrupt calibration is refused wherever it comes from and the previous one
// stays in force.
//
// Camera file (`<camera>.yaml`):
//   camera, width_px, height_px, camera_matrix (3x3), distortion_model
//   ("plumb_bob"), distortion_coefficients (1x5: k1 k2 p1 p2 k3),
//   reprojection_rms_px, view_count, version, stamp_ns (string)
// Registration file (`<name>.yaml`, e.g. nir_T_plenoptic.yaml):
//   name, parent_frame, child_frame, transform (4x4, mm, parent_T_child),
//   residual_rms_mm, residual_rms_rad, view_count, version, stamp_ns
#pragma once

#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/geometry/pinhole_camera.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibration {

// Finite, positive focal lengths, principal point inside the image,
// plumb_bob with 5 coefficients (or none), resolution > 0.
Status validate(const msg::CameraCalibration& c);
// Finite, unit quaternion (|q| within 1e-6 of 1), frames named.
Status validate(const msg::Registration& r);

Status write_camera_calibration(const std::string& path, const msg::CameraCalibration& c);
Result<msg::CameraCalibration> read_camera_calibration(const std::string& path);
Status write_registration(const std::string& path, const msg::Registration& r);
// Refuses rotations that are not orthonormal (|R^T R - I| > 1e-6) or mirror.
Result<msg::Registration> read_registration(const std::string& path);

// The same intrinsics as a ROS camera_info YAML (image_width, camera_matrix
// {rows, cols, data}, distortion_model, distortion_coefficients,
// rectification_matrix, projection_matrix), which ROS tools and
// camera_calibration_parsers read; and its reader.
Status write_camera_info(const std::string& path, const msg::CameraCalibration& c);
Result<msg::CameraCalibration> read_camera_info(const std::string& path);

// A file of any of these kinds, told apart by its keys (camera_info files by
// having no OpenCV "%YAML:1.0" header).
struct CalibrationFile {
    bool is_camera = false;
    msg::CameraCalibration camera;
    msg::Registration registration;
};
Result<CalibrationFile> read_calibration_file(const std::string& path);

geometry::PinholeCamera to_pinhole(const msg::CameraCalibration& c);

}  // namespace nirtrack::calibration
