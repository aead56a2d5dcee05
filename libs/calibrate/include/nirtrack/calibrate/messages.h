// Calibration results as the messages and files the services exchange:
// a camera model <-> CameraCalibration, a transform -> Registration, a model
// on an image of another size, and the numbers of the logs and quality maps.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "nirtrack/calibrate/intrinsics.h"
#include "nirtrack/msg/calibration.h"

namespace nirtrack::calibrate {

msg::CameraCalibration to_message(const std::string& camera, const CameraModel& m,
                                  const std::string& version);
CameraModel from_message(const msg::CameraCalibration& c);

// parent_T_child with its residuals and the number of views it came from.
msg::Registration to_registration(const std::string& parent, const std::string& child,
                                  const Eigen::Isometry3d& t, double rms_mm, double rms_rad, int views);

// The same camera on an image `factor` times the size (width x height),
// pixel centres at integer coordinates.
CameraModel resized(const CameraModel& m, double factor, int width, int height);

// A number with `precision` significant digits, as the logs and the version's quality map show it.
std::string fmt(double v, int precision = 4);

}  // namespace nirtrack::calibrate
