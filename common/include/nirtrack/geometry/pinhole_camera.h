// Pinhole camera with radial/tangential lens distortion (the OpenCV
// "plumb_bob" model: k1, k2, p1, p2, k3), in the camera optical frame
// (x right, y down, z forward; mm). Shared by the bench (rendering), the
// tracker (undistortion, eq. 4 of the seed paper) and calibration.
//
//   normalised  x = X/Z, y = Y/Z
//   r² = x² + y²
//   x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)
//   y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy      (pixel centres at integer u, v)
#pragma once

#include <Eigen/Core>

namespace nirtrack::geometry {

struct PinholeCamera {
    int width_px = 2048;
    int height_px = 1088;
    double fx_px = 2909.0;
    double fy_px = 2909.0;
    double cx_px = 1023.5;
    double cy_px = 543.5;
    double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

    // Distorted pixel of a point in the camera frame; false if behind the camera.
    bool project(const Eigen::Vector3d& point_camera_mm, Eigen::Vector2d& pixel) const;
    // Applies distortion to normalised coordinates.
    Eigen::Vector2d distort(const Eigen::Vector2d& normalised) const;
    // Inverse of distort (fixed-point iteration; exact to 1e-12 within the
    // image for realistic lenses).
    Eigen::Vector2d undistort(const Eigen::Vector2d& distorted_normalised) const;
    // Undistorted pixel (same fx, fy, cx, cy) of a distorted pixel.
    Eigen::Vector2d undistort_pixel(const Eigen::Vector2d& pixel) const;
    // Unit ray in the camera frame through a distorted pixel.
    Eigen::Vector3d ray(const Eigen::Vector2d& pixel) const;
    bool has_distortion() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0 || k3 != 0; }
};

}  // namespace nirtrack::geometry
