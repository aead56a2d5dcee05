#include "nirtrack/sim/realism.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "nirtrack/sim/scenario.h"
#include "nirtrack/sim/scene.h"

namespace nirtrack::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
}  // namespace

void RealismOptions::declare(ConfigSchema& s) {
    s.add("realism.mount_tilt_deg", &mount_tilt_deg,
          "realistic preset: fixed tilt of the fixture / patch normal from the plenoptic axis, degrees", 0.0,
          60.0);
    s.add("realism.mount_tilt_azimuth_deg", &mount_tilt_azimuth_deg,
          "realistic preset: direction of that tilt about the plenoptic axis, degrees", -360.0, 360.0);
    s.add("realism.tilt_amplitude_deg", &tilt_amplitude_deg,
          "realistic preset: on a moving path, the fixture also rocks about its x and y axes by this "
          "much, degrees",
          0.0, 45.0);
    s.add("realism.yaw_amplitude_deg", &yaw_amplitude_deg,
          "realistic preset: ... and yaws about its normal by this much, degrees", 0.0, 180.0);
    s.add("realism.rotation_period_s", &rotation_period_s,
          "realistic preset: period of the rocking about x (about y: 1.31 x, yaw: 1.73 x), s", 0.5, 3600.0);
    s.add("realism.blur_step_px", &blur_step_px,
          "realistic preset: motion blur integrates the exposure in sub-steps of at most this much marker "
          "travel, px",
          0.05, 5.0);
    s.add("realism.plenoptic_motion_blur", &plenoptic_motion_blur,
          "realistic preset: the plenoptic frame integrates the moving scene over its exposure too (up to 3 "
          "sub-steps of at most 0.25 mm of travel)");
    s.add("realism.marker_position_tolerance_mm", &marker_position_tolerance_mm,
          "realistic preset: each marker's dome sits within +- this of its nominal x and y, mm", 0.0, 2.0);
    s.add("realism.marker_height_tolerance_mm", &marker_height_tolerance_mm,
          "realistic preset: ... and within +- this above or below the plate, mm", 0.0, 2.0);
    s.add("realism.marker_radius_tolerance", &marker_radius_tolerance,
          "realistic preset: each dome's radius within +- this share of nominal", 0.0, 0.5);
    s.add("realism.marker_brightness_tolerance", &marker_brightness_tolerance,
          "realistic preset: each marker's dye load within +- this share of nominal", 0.0, 0.5);
    s.add("realism.nir_f_number", &nir_f_number, "realistic preset: NIR lens f-number (depth of field)", 0.7,
          32.0);
    s.add("realism.nir_focus_mm", &nir_focus_mm, "realistic preset: NIR lens focus distance, mm", 50.0,
          5000.0);
    s.add("realism.nir_vignetting", &nir_vignetting,
          "realistic preset: natural cos^4 vignetting of the NIR lens");
    s.add("realism.nir_prism_s1", &nir_prism_s1,
          "realistic preset: NIR lens thin-prism distortion s1 (x_d += s1 r^2; outside the plumb-bob model)",
          -0.05, 0.05);
    s.add("realism.nir_prism_s3", &nir_prism_s3, "realistic preset: ... s3 (y_d += s3 r^2)", -0.05, 0.05);
    s.add("realism.nir_k3", &nir_k3, "realistic preset: NIR lens radial distortion k3 (r^6)", -1.0, 1.0);
    s.add("realism.read_noise_e", &read_noise_e,
          "realistic preset: NIR read noise, electrons rms (replaces nir.read_noise_e)", 0.0, 100.0);
    s.add("realism.full_well_e", &full_well_e, "realistic preset: NIR pixel full well, electrons", 100.0,
          1e6);
    s.add("realism.dark_current_e_s", &dark_current_e_s,
          "realistic preset: NIR dark current, electrons per second (25 C)", 0.0, 1e6);
    s.add("realism.dsnu_e_s", &dsnu_e_s, "realistic preset: dark signal non-uniformity, e-/s rms", 0.0, 1e6);
    s.add("realism.prnu", &prnu, "realistic preset: photo-response non-uniformity, rms share", 0.0, 0.2);
    s.add("realism.hot_pixel_fraction", &hot_pixel_fraction, "realistic preset: share of hot pixels", 0.0,
          0.01);
    s.add("realism.hot_pixel_factor", &hot_pixel_factor,
          "realistic preset: a hot pixel's dark current, in units of the mean dark current", 1.0, 1e5);
    s.add("realism.dead_pixel_fraction", &dead_pixel_fraction,
          "realistic preset: share of dead pixels (no response)", 0.0, 0.01);
    s.add("realism.row_noise_e", &row_noise_e, "realistic preset: row noise per row and frame, e- rms", 0.0,
          100.0);
    s.add("realism.nir_surface", &nir_surface,
          "realistic preset: the fixture / patch is seen in the NIR image (its own texture, moving with it, "
          "and glints of the excitation light on its wet surface)");
    s.add("realism.wet_slope_deg", &wet_slope_deg,
          "realistic preset: rms micro-slope of the wet surface, degrees", 0.0, 45.0);
    s.add("realism.glint_width_deg", &glint_width_deg,
          "realistic preset: angular width (sigma) of a glint of the excitation ring, degrees", 0.1, 30.0);
    s.add("realism.glint_peak_dn", &glint_peak_dn,
          "realistic preset: a glint's peak, DN at 50,000 us / gain 40", 0.0, 1000.0);
    s.add(
        "realism.robot_flange_T_fixture", &robot_flange_T_fixture,
        "realistic preset: the fixture on the robot's flange, 'x y z rx ry rz' (mm, degrees; rotation Rz Ry "
        "Rx): the robot reports the flange, the calibration's robot workflow must find this offset");
    s.add("realism.robot_latency_ms", &robot_latency_ms,
          "realistic preset: a robot pose is this old when it is published, ms", 0.0, 1000.0);
    s.add("realism.robot_clock_offset_ms", &robot_clock_offset_ms,
          "realistic preset: the robot stamps its poses with its own clock, this far ahead of the host's, ms",
          -1000.0, 1000.0);
    s.add("realism.camera_ptp", &camera_ptp,
          "realistic preset: the cameras are PTP-synchronised to the host (their stamps are host time); "
          "otherwise each stamps frames by its own clock (realism.*_clock_*)");
    s.add("realism.nir_clock_uptime_s", &nir_clock_uptime_s,
          "realistic preset: the NIR camera's clock when the bench starts (it counts from power-up), s", 0.0,
          1e9);
    s.add("realism.nir_clock_drift_ppm", &nir_clock_drift_ppm,
          "realistic preset: the NIR camera's clock rate error against the host's, ppm", -1000.0, 1000.0);
    s.add("realism.plenoptic_clock_uptime_s", &plenoptic_clock_uptime_s,
          "realistic preset: the plenoptic camera's clock when the bench starts, s", 0.0, 1e9);
    s.add("realism.plenoptic_clock_drift_ppm", &plenoptic_clock_drift_ppm,
          "realistic preset: the plenoptic camera's clock rate error against the host's, ppm", -1000.0,
          1000.0);
    s.add("realism.link_mbit_s", &link_mbit_s,
          "realistic preset: the GigE link's rate: a frame is sent when its payload would have crossed it "
          "after the exposure (0: as soon as it is rendered), Mbit/s",
          0.0, 1e5);
    s.add("realism.blood_thickness_variation", &blood_thickness_variation,
          "realistic preset: relative rms of the blood film's thickness over the surface", 0.0, 2.0);
    s.add("realism.blood_feature_mm", &blood_feature_mm,
          "realistic preset: typical size of the blood film's thickness variations, mm", 0.1, 100.0);
    s.add("realism.blood_flow_mm_s", &blood_flow_mm_s,
          "realistic preset: speed at which the blood film flows across the surface, mm/s", 0.0, 100.0);
    s.add("realism.tissue_thickness_variation", &tissue_thickness_variation,
          "realistic preset: relative rms of the tissue layer's thickness over the surface", 0.0, 2.0);
    s.add("realism.tissue_feature_mm", &tissue_feature_mm,
          "realistic preset: typical size of the tissue layer's thickness variations, mm", 0.1, 100.0);
    s.add("realism.ambient_dn", &ambient_dn,
          "realistic preset: operating lights' NIR past the emission filter, DN at 50,000 us / gain 40", 0.0,
          100.0);
    s.add("realism.flicker_hz", &flicker_hz,
          "realistic preset: the lights' flicker frequency (twice the mains: 100 or 120 Hz)", 1.0, 10000.0);
    s.add("realism.flicker_modulation", &flicker_modulation,
          "realistic preset: the lights' flicker modulation, (max - min) / (max + min)", 0.0, 1.0);
}

bool realistic(const ScenarioOptions& s) {
    return s.preset == "realistic";
}

bool robot_model(const ScenarioOptions& s, RobotModel& m) {
    m = RobotModel{};
    if (!realistic(s)) return true;
    Transform pose;
    if (!parse_pose(s.realism.robot_flange_T_fixture, pose)) return false;
    m.flange_T_fixture = pose;
    m.latency_s = 1e-3 * s.realism.robot_latency_ms;
    m.clock_offset_s = 1e-3 * s.realism.robot_clock_offset_ms;
    return true;
}

int64_t DeviceClock::device_ns(int64_t host_ns) const {
    if (synchronised) return host_ns;
    const double since = static_cast<double>(host_ns - host_start_ns);
    return uptime_ns + static_cast<int64_t>(std::llround(since * (1.0 + drift)));
}

DeviceClock camera_clock(const ScenarioOptions& s, const std::string& camera, int64_t host_start_ns) {
    DeviceClock c;
    if (!realistic(s) || s.realism.camera_ptp) return c;
    const bool nir = camera == "nir";
    c.synchronised = false;
    c.host_start_ns = host_start_ns;
    c.uptime_ns = static_cast<int64_t>(
        std::llround(1e9 * (nir ? s.realism.nir_clock_uptime_s : s.realism.plenoptic_clock_uptime_s)));
    c.drift = 1e-6 * (nir ? s.realism.nir_clock_drift_ppm : s.realism.plenoptic_clock_drift_ppm);
    return c;
}

Eigen::Matrix3d tool_rotation(const ScenarioOptions& s, const Eigen::Matrix3d& world_R_plenoptic, double t) {
    if (!realistic(s)) return Eigen::Matrix3d::Identity();
    const RealismOptions& r = s.realism;
    // The mount: the tool's z (towards the cameras, world +z) tilted about an
    // axis in the plenoptic image plane.
    const double az = r.mount_tilt_azimuth_deg * kDeg;
    const Eigen::Vector3d axis_plenoptic(std::cos(az), std::sin(az), 0.0);
    const Eigen::Vector3d axis = (world_R_plenoptic * axis_plenoptic).normalized();
    Eigen::Matrix3d R(Eigen::AngleAxisd(r.mount_tilt_deg * kDeg, axis).toRotationMatrix());
    if (s.motion_path != "static") {
        const double w = 2 * kPi / r.rotation_period_s;
        const double ax = r.tilt_amplitude_deg * kDeg * std::sin(w * t);
        const double ay = r.tilt_amplitude_deg * kDeg * std::sin(w / 1.31 * t + 1.1);
        const double az_t = r.yaw_amplitude_deg * kDeg * std::sin(w / 1.73 * t + 2.3);
        R = R * Eigen::AngleAxisd(az_t, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX());
    }
    return R;
}

std::vector<BuiltMarker> built_markers(const ScenarioOptions& s, int count) {
    std::vector<BuiltMarker> out(static_cast<size_t>(std::max(0, count)));
    if (!realistic(s)) return out;
    std::mt19937_64 rng(static_cast<uint64_t>(s.seed) * 0x9e3779b97f4a7c15ULL + 17);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const RealismOptions& r = s.realism;
    for (BuiltMarker& m : out) {
        m.offset_mm =
            Eigen::Vector3d(u(rng) * r.marker_position_tolerance_mm, u(rng) * r.marker_position_tolerance_mm,
                            u(rng) * r.marker_height_tolerance_mm);
        m.radius_factor = 1.0 + u(rng) * r.marker_radius_tolerance;
        m.brightness_factor = 1.0 + u(rng) * r.marker_brightness_tolerance;
    }
    return out;
}

NirLens::NirLens(const geometry::PinholeCamera& camera, const ScenarioOptions& s) : camera_(camera) {
    if (!realistic(s)) return;
    const RealismOptions& r = s.realism;
    s1_ = r.nir_prism_s1;
    s3_ = r.nir_prism_s3;
    k3_ = r.nir_k3;
    vignetting_ = r.nir_vignetting;
    focal_mm_ = s.nir_focal_mm;
    pixel_mm_ = s.nir_pixel_mm;
    aperture_mm_ = s.nir_focal_mm / r.nir_f_number;
    focus_mm_ = r.nir_focus_mm;
}

Eigen::Vector2d NirLens::distort(const Eigen::Vector2d& xn) const {
    const double x = xn.x(), y = xn.y(), r2 = x * x + y * y;
    const geometry::PinholeCamera& c = camera_;
    const double k3 = c.k3 + k3_;
    const double radial = 1 + c.k1 * r2 + c.k2 * r2 * r2 + k3 * r2 * r2 * r2;
    return {x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x) + s1_ * r2,
            y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y + s3_ * r2};
}

bool NirLens::project(const Eigen::Vector3d& p, Eigen::Vector2d& pixel) const {
    if (!(p.z() > 1e-9)) return false;
    const Eigen::Vector2d d = distort({p.x() / p.z(), p.y() / p.z()});
    pixel = {camera_.fx_px * d.x() + camera_.cx_px, camera_.fy_px * d.y() + camera_.cy_px};
    return true;
}

Eigen::Vector2d NirLens::normalised(const Eigen::Vector2d& pixel) const {
    const Eigen::Vector2d target((pixel.x() - camera_.cx_px) / camera_.fx_px,
                                 (pixel.y() - camera_.cy_px) / camera_.fy_px);
    // Newton on distort(x) = target, with a numerical Jacobian (smooth, near
    // the identity: 3-5 iterations to 1e-12).
    Eigen::Vector2d x = target;
    for (int it = 0; it < 20; ++it) {
        const Eigen::Vector2d f = distort(x) - target;
        if (f.squaredNorm() < 1e-24) break;
        constexpr double h = 1e-7;
        Eigen::Matrix2d J;
        J.col(0) = (distort(x + Eigen::Vector2d(h, 0)) - distort(x)) / h;
        J.col(1) = (distort(x + Eigen::Vector2d(0, h)) - distort(x)) / h;
        x -= J.inverse() * f;
    }
    return x;
}

double NirLens::vignetting(double x_px, double y_px) const {
    if (!vignetting_) return 1.0;
    const Eigen::Vector2d xn = normalised({x_px, y_px});
    const double c2 = 1.0 / (1.0 + xn.squaredNorm());  // cos^2 of the field angle
    return c2 * c2;
}

double NirLens::defocus_diameter_px(double z_mm) const {
    if (!(aperture_mm_ > 0) || !(z_mm > focal_mm_) || !(focus_mm_ > focal_mm_)) return 0.0;
    // Thin lens: c = A f |z - z_f| / (z (z_f - f)), on the sensor.
    const double c_mm =
        aperture_mm_ * focal_mm_ * std::abs(z_mm - focus_mm_) / (z_mm * (focus_mm_ - focal_mm_));
    return c_mm / pixel_mm_;
}

SensorPattern sensor_pattern(const ScenarioOptions& s, int width, int height) {
    SensorPattern p;
    const size_t n = static_cast<size_t>(width) * static_cast<size_t>(height);
    p.gain.assign(n, 1.0f);
    p.dark_e_s.assign(n, 0.0f);
    if (!realistic(s)) return p;
    const RealismOptions& r = s.realism;
    std::mt19937_64 rng(static_cast<uint64_t>(s.seed) * 0xbf58476d1ce4e5b9ULL + 29);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (size_t i = 0; i < n; ++i) {
        p.gain[i] = std::max(0.0f, 1.0f + static_cast<float>(r.prnu) * g(rng));
        p.dark_e_s[i] = std::max(0.0f, static_cast<float>(r.dark_current_e_s + r.dsnu_e_s * g(rng)));
        const double x = u(rng);
        if (x < r.hot_pixel_fraction) {
            p.dark_e_s[i] = static_cast<float>(r.dark_current_e_s * r.hot_pixel_factor);
            ++p.hot;
        } else if (x < r.hot_pixel_fraction + r.dead_pixel_fraction) {
            p.gain[i] = 0.0f;
            p.dark_e_s[i] = 0.0f;
            ++p.dead;
        }
    }
    return p;
}

LayerFilm::LayerFilm(const ScenarioOptions& s) {
    const bool blood = s.occlusion_kind == "blood", tissue = s.occlusion_kind == "tissue";
    if (!realistic(s) || !(blood || tissue)) return;
    const RealismOptions& r = s.realism;
    variation_ = blood ? r.blood_thickness_variation : r.tissue_thickness_variation;
    if (!(variation_ > 0)) return;
    const double feature = blood ? r.blood_feature_mm : r.tissue_feature_mm;
    std::mt19937_64 rng(static_cast<uint64_t>(s.seed) * 0x9e3779b97f4a7c15ULL + (blood ? 29 : 31));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 6; ++i) {
        const double wavelength = feature * (0.7 + 0.7 * u(rng)), a = 2 * kPi * u(rng);
        waves_.push_back(
            {2 * kPi / wavelength * Eigen::Vector2d(std::cos(a), std::sin(a)), 2 * kPi * u(rng)});
    }
    const double flow_a = 2 * kPi * u(rng);
    if (blood) flow_ = r.blood_flow_mm_s * Eigen::Vector2d(std::cos(flow_a), std::sin(flow_a));
}

double LayerFilm::ratio(double x, double y, double t, Eigen::Vector2d* gradient) const {
    if (gradient) gradient->setZero();
    if (waves_.empty()) return 1.0;
    const Eigen::Vector2d p = Eigen::Vector2d(x, y) - flow_ * t;
    const double norm = std::sqrt(2.0 / static_cast<double>(waves_.size()));
    double f = 0;
    Eigen::Vector2d df(0, 0);
    if (gradient) {
        for (const Wave& w : waves_) {
            const double a = w.k.dot(p) + w.phase;
            f += std::cos(a);
            df -= std::sin(a) * w.k;
        }
    } else {  // (a separate loop: GCC turns a cos and a conditional sin into sincos)
        for (const Wave& w : waves_) f += std::cos(w.k.dot(p) + w.phase);
    }
    const double ratio = 1.0 + variation_ * norm * f;
    if (ratio < 0.1) return 0.1;
    if (gradient) *gradient = variation_ * norm * df;
    return ratio;
}

double flicker_factor(const ScenarioOptions& s, double t0, double exposure_s) {
    if (!realistic(s)) return 1.0;
    const double w = 2 * kPi * s.realism.flicker_hz, m = s.realism.flicker_modulation;
    if (!(exposure_s > 0)) return 1.0 + m * std::cos(w * t0);
    return 1.0 + m * (std::sin(w * (t0 + exposure_s)) - std::sin(w * t0)) / (w * exposure_s);
}

std::vector<double> exposure_substeps(const ScenarioOptions& s, double t_mid, double exposure_s,
                                      double image_speed_px_s) {
    if (!realistic(s) || !(exposure_s > 0) || !(image_speed_px_s > 0)) return {t_mid};
    const double travel = image_speed_px_s * exposure_s;
    const int n = std::clamp(static_cast<int>(std::ceil(travel / s.realism.blur_step_px)), 1, 1024);
    std::vector<double> t(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) t[static_cast<size_t>(k)] = t_mid + exposure_s * ((k + 0.5) / n - 0.5);
    return t;
}

}  // namespace nirtrack::sim
