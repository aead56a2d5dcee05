#include "nirtrack/geometry/plenoptic_geometry.h"

#include <cmath>
#include <limits>

namespace nirtrack::geometry {

namespace {
constexpr double kRowStep = 0.86602540378443864676;  // sqrt(3)/2

Eigen::Vector2d rotate(const Eigen::Vector2d& p, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    return {c * p.x() - s * p.y(), s * p.x() + c * p.y()};
}
}  // namespace

double PlenopticGeometry::lens_pitch_px() const {
    return micro_image_pitch_px * main_lens_to_mla_mm / (main_lens_to_mla_mm + mla_to_sensor_mm);
}

Eigen::Vector2d PlenopticGeometry::micro_image_center_px(int i, int j) const {
    const double shift = (j & 1) ? 0.5 : 0.0;
    const Eigen::Vector2d grid((i + shift) * micro_image_pitch_px, j * kRowStep * micro_image_pitch_px);
    return Eigen::Vector2d(mla_offset_x_px, mla_offset_y_px) + rotate(grid, mla_rotation_rad);
}

Eigen::Vector2d PlenopticGeometry::lens_center_px(int i, int j) const {
    const Eigen::Vector2d axis(sensor_center_u(), sensor_center_v());
    const double scale = main_lens_to_mla_mm / (main_lens_to_mla_mm + mla_to_sensor_mm);
    return axis + (micro_image_center_px(i, j) - axis) * scale;
}

int PlenopticGeometry::lens_type(int i, int j) const {
    const int q = i - (j >= 0 ? j / 2 : (j - 1) / 2);
    const int r = j;
    const int t = (((-q) % 3 + 3) % 3 + r) % 3;
    return (t + 3) % 3;
}

bool PlenopticGeometry::nearest_lens(const Eigen::Vector2d& sensor_px, int& best_i, int& best_j) const {
    const Eigen::Vector2d grid =
        rotate(sensor_px - Eigen::Vector2d(mla_offset_x_px, mla_offset_y_px), -mla_rotation_rad) /
        micro_image_pitch_px;
    const int j0 = static_cast<int>(std::lround(grid.y() / kRowStep));
    double best = std::numeric_limits<double>::max();
    best_i = best_j = -1;
    for (int j = j0 - 1; j <= j0 + 1; ++j) {
        const double shift = (j & 1) ? 0.5 : 0.0;
        const int i0 = static_cast<int>(std::lround(grid.x() - shift));
        for (int i = i0 - 1; i <= i0 + 1; ++i) {
            const double dx = grid.x() - (i + shift), dy = grid.y() - j * kRowStep;
            const double d2 = dx * dx + dy * dy;
            if (d2 < best) {
                best = d2;
                best_i = i;
                best_j = j;
            }
        }
    }
    return best_i >= 0 && best_j >= 0 && best_i < mla_columns && best_j < mla_rows;
}

double PlenopticGeometry::virtual_depth_of_z(double z_mm) const {
    const double z_image = main_lens_focal_mm * z_mm / (z_mm - main_lens_focal_mm);
    return (z_image - main_lens_to_mla_mm) / mla_to_sensor_mm;
}

double PlenopticGeometry::z_of_virtual_depth(double v) const {
    const double z_image = main_lens_to_mla_mm + v * mla_to_sensor_mm;
    return main_lens_focal_mm * z_image / (z_image - main_lens_focal_mm);
}

bool PlenopticGeometry::project_through_lens(const Eigen::Vector3d& p, int i, int j,
                                             Eigen::Vector2d& sensor_px) const {
    if (p.z() <= main_lens_focal_mm) return false;
    const double z_image = main_lens_focal_mm * p.z() / (p.z() - main_lens_focal_mm);
    const double v = (z_image - main_lens_to_mla_mm) / mla_to_sensor_mm;
    // Lateral image position in (flipped) pixel units: the physical image is at
    // -X z_i / Z; the flip of the pixel frame makes it +X z_i / Z / pixel.
    const Eigen::Vector2d axis(sensor_center_u(), sensor_center_v());
    const Eigen::Vector2d image_px = axis + Eigen::Vector2d(p.x(), p.y()) * (z_image / p.z()) / pixel_size_mm;
    const Eigen::Vector2d c = lens_center_px(i, j);
    sensor_px = c + (image_px - c) / v;
    return true;
}

void PlenopticGeometry::pixel_ray(const Eigen::Vector2d& sensor_px, int i, int j, Eigen::Vector3d& origin,
                                  Eigen::Vector3d& direction) const {
    const Eigen::Vector2d axis(sensor_center_u(), sensor_center_v());
    // Flipped-frame lateral positions in mm (physical = -flipped).
    const Eigen::Vector2d s = (sensor_px - axis) * pixel_size_mm;
    const Eigen::Vector2d c = (lens_center_px(i, j) - axis) * pixel_size_mm;
    const double D = main_lens_to_mla_mm, d = mla_to_sensor_mm, F = main_lens_focal_mm;
    // The chief ray through the micro-lens centre meets the main lens here.
    const Eigen::Vector2d m = c + (c - s) * (D / d);
    // Conjugate of the sensor point: object-space point the ray also passes.
    const double zi = D + d;
    const double zo = F * zi / (zi - F);
    const Eigen::Vector2d o = s * (zo / zi);  // flipped lateral image s maps to +s zo/zi in object space
    // Physical object-space coordinates: the flipped frame maps to physical by
    // -1 behind the lens, and the lens inverts once more: object lateral = +.
    origin = Eigen::Vector3d(-m.x(), -m.y(), 0.0);
    const Eigen::Vector3d target(o.x(), o.y(), zo);
    direction = (target - origin).normalized();
}

std::string PlenopticGeometry::validate() const {
    if (sensor_width_px <= 0 || sensor_height_px <= 0) return "sensor size must be positive";
    if (!(pixel_size_mm > 0)) return "pixel_size_mm must be positive";
    if (!(main_lens_focal_mm > 0)) return "main_lens_focal_mm must be positive";
    if (!(main_lens_to_mla_mm > 0) || !(mla_to_sensor_mm > 0)) return "lens distances must be positive";
    if (!(micro_image_pitch_px > 2)) return "micro_image_pitch_px must exceed 2 px";
    if (!(micro_image_diameter_px > 0) || micro_image_diameter_px > micro_image_pitch_px * 1.01) {
        return "micro_image_diameter_px must be in (0, pitch]";
    }
    if (mla_columns <= 0 || mla_rows <= 0) return "MLA must have rows and columns";
    if (main_lens_to_mla_mm + mla_to_sensor_mm <= main_lens_focal_mm) {
        return "sensor must lie beyond the main lens focal length (D + d > F)";
    }
    for (double f : lens_focal_mm) {
        // 0: not known (a Raytrix calibration file does not give them; the
        // depth service does not use them, only the bench's renderer does).
        if (!(f >= 0) || !std::isfinite(f))
            return "micro-lens focal lengths must be positive, or 0 for unknown";
    }
    return "";
}

}  // namespace nirtrack::geometry
