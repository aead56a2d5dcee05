#include "nirtrack/geometry/pinhole_camera.h"

#include <Eigen/LU>

namespace nirtrack::geometry {

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& n) const {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Vector2d PinholeCamera::undistort(const Eigen::Vector2d& d) const {
    if (!has_distortion()) return d;
    // Newton iteration on distort(n) = d with the analytic Jacobian.
    Eigen::Vector2d n = d;
    for (int i = 0; i < 20; ++i) {
        const double x = n.x(), y = n.y();
        const double r2 = x * x + y * y;
        const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        const double dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);  // d radial / d r2
        Eigen::Matrix2d j;
        j(0, 0) = radial + x * dradial * 2.0 * x + 2.0 * p1 * y + p2 * 6.0 * x;
        j(0, 1) = x * dradial * 2.0 * y + 2.0 * p1 * x + p2 * 2.0 * y;
        j(1, 0) = y * dradial * 2.0 * x + p1 * 2.0 * x + 2.0 * p2 * y;
        j(1, 1) = radial + y * dradial * 2.0 * y + p1 * 6.0 * y + 2.0 * p2 * x;
        const Eigen::Vector2d step = j.inverse() * (distort(n) - d);
        n -= step;
        if (step.squaredNorm() < 1e-28) break;
    }
    return n;
}

bool PinholeCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d& pixel) const {
    if (p.z() <= 1e-9) return false;
    const Eigen::Vector2d d = distort({p.x() / p.z(), p.y() / p.z()});
    pixel = {fx_px * d.x() + cx_px, fy_px * d.y() + cy_px};
    return true;
}

Eigen::Vector2d PinholeCamera::undistort_pixel(const Eigen::Vector2d& pixel) const {
    const Eigen::Vector2d n = undistort({(pixel.x() - cx_px) / fx_px, (pixel.y() - cy_px) / fy_px});
    return {fx_px * n.x() + cx_px, fy_px * n.y() + cy_px};
}

Eigen::Vector3d PinholeCamera::ray(const Eigen::Vector2d& pixel) const {
    const Eigen::Vector2d n = undistort({(pixel.x() - cx_px) / fx_px, (pixel.y() - cy_px) / fy_px});
    return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

}  // namespace nirtrack::geometry
