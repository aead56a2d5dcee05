// The realistic bench's models, each a pure function of the scenario (and its
// seed) that the renderers and the scene call: the fixture's rotation, the
// markers as built, the NIR lens as it really is (vignetting, depth of field,
// a distortion that is not the plumb-bob model), the sensor's fixed pattern,
// the operating lights' flicker and the exposure's sub-steps for motion blur.
// On the `ideal` preset every model is off and the bench is the one the
// tracker was first tuned on. docs/simulation.md gives every value's source.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/geometry/pinhole_camera.h"

namespace nirtrack::sim {

struct ScenarioOptions;

struct RealismOptions {
    // 6-DoF motion: the fixture / patch is mounted tilted to the plenoptic
    // axis and, on a moving path, rocks about two axes and yaws.
    double mount_tilt_deg = 12.0;          // fixed tilt of the fixture's normal from the plenoptic axis
    double mount_tilt_azimuth_deg = 35.0;  // direction of that tilt about the plenoptic axis
    double tilt_amplitude_deg = 12.0;      // + oscillation about the tool's x and y axes (moving paths)
    double yaw_amplitude_deg = 25.0;       // oscillation about the tool's normal (moving paths)
    double rotation_period_s = 24.0;       // of the tilt about x; y and yaw at 1.31 x and 1.73 x it

    // Motion blur: the exposure integrated in sub-steps of at most this many
    // pixels of marker travel.
    double blur_step_px = 0.5;
    bool plenoptic_motion_blur = true;  // the plenoptic frame too (up to 3 sub-steps)

    // Markers as built: per-marker deviation from the nominal layout (uniform
    // within the tolerance, from the seed).
    double marker_position_tolerance_mm = 0.1;  // each of x, y
    double marker_height_tolerance_mm = 0.05;   // dome base above the plate
    double marker_radius_tolerance = 0.05;      // relative
    double marker_brightness_tolerance = 0.05;  // relative (dye load)

    // NIR optics.
    double nir_f_number = 2.0;    // aperture: depth of field
    double nir_focus_mm = 257.0;  // focus distance (the work centre)
    bool nir_vignetting = true;   // natural cos^4 fall-off of the field angle
    double nir_prism_s1 = 6e-4;   // thin-prism distortion (not in the plumb-bob model the calibration fits)
    double nir_prism_s3 = -4e-4;
    double nir_k3 = 0.004;  // 6th-order radial term (the bench's plumb-bob leaves it 0)

    // NIR sensor (CMV2000/CMV4000 pixel).
    double read_noise_e = 13.0;  // replaces nir.read_noise_e
    double full_well_e = 13500.0;
    double dark_current_e_s = 125.0;   // at 25 C
    double dsnu_e_s = 40.0;            // dark current non-uniformity, rms
    double prnu = 0.01;                // photo-response non-uniformity, rms (relative)
    double hot_pixel_fraction = 1e-4;  // dark current x hot_pixel_factor
    double hot_pixel_factor = 400.0;
    double dead_pixel_fraction = 2e-5;  // no response
    double row_noise_e = 3.0;           // per row and frame, rms

    // The NIR scene: the fixture / patch glows in the NIR image (excitation
    // leakage and autofluorescence, nir.background_dn) with its own texture,
    // moving with it; its wet surface reflects the excitation ring at the
    // camera as glints where its micro-slopes face the camera.
    bool nir_surface = true;
    double wet_slope_deg = 6.0;    // rms micro-slope of the wet surface
    double glint_width_deg = 2.0;  // the ring's angular half-size seen in a mirror normal (sigma)
    double glint_peak_dn = 90.0;   // at 50,000 us / gain 40

    // The robot: the fixture sits on its flange with an offset the calibration must find, and it
    // reports the flange's pose late and stamped by its own clock.
    std::string robot_flange_T_fixture = "10 -6 42 4 -3 15";  // "x y z rx ry rz", mm and degrees
    double robot_latency_ms = 4.0;                            // the pose is this old when it is published
    double robot_clock_offset_ms = 1.5;                       // the robot's clock ahead of the host's

    // The cameras' clocks: each camera stamps its frames by its own clock, which counts from its
    // power-up and runs at its crystal's rate, unless it is PTP-synchronised (`camera_ptp`). A frame
    // reaches the host once its payload has crossed the GigE link.
    bool camera_ptp = false;
    double nir_clock_uptime_s = 29817.0;  // the NIR camera's clock when the bench starts
    double nir_clock_drift_ppm = 23.0;
    double plenoptic_clock_uptime_s = 4102.0;
    double plenoptic_clock_drift_ppm = -17.0;
    double link_mbit_s = 1000.0;  // 0: a frame is sent as soon as it is rendered

    // The occlusion layer is not a uniform sheet: its thickness varies over the surface (a smooth
    // random field of this relative rms and feature size), and blood flows across the surface.
    double blood_thickness_variation = 0.4;  // relative rms of the film's thickness
    double blood_feature_mm = 3.0;           // the field's typical wavelength
    double blood_flow_mm_s = 1.2;            // film flow (Nusselt: rho g sin(30 deg) d^2 / 3 mu at 50 um)
    double tissue_thickness_variation = 0.2;
    double tissue_feature_mm = 6.0;

    // Operating lights: ambient NIR past the filter, flickering at 100 Hz.
    double ambient_dn = 6.0;  // at 50,000 us / gain 40
    double flicker_hz = 100.0;
    double flicker_modulation = 0.3;  // (max - min) / (max + min)

    void declare(ConfigSchema& schema);
};

// True when the scenario's preset is the realistic one.
bool realistic(const ScenarioOptions& scenario);

// The robot as it reports (identity, 0 and 0 on the ideal preset).
struct RobotModel {
    Eigen::Isometry3d flange_T_fixture = Eigen::Isometry3d::Identity();
    double latency_s = 0.0;       // a published pose was sampled this long before
    double clock_offset_s = 0.0;  // its stamp = sample time + this
};
// False (and the identity) if realism.robot_flange_T_fixture does not parse.
bool robot_model(const ScenarioOptions& scenario, RobotModel& model);

// A camera's clock against the host's: device = uptime + (host - host at the bench's start)
// (1 + drift). The identity when the camera is PTP-synchronised, and on the ideal preset.
struct DeviceClock {
    bool synchronised = true;  // PTP: the camera's stamps are host time
    int64_t host_start_ns = 0;
    int64_t uptime_ns = 0;
    double drift = 0.0;  // relative rate error (ppm * 1e-6)
    int64_t device_ns(int64_t host_ns) const;
};
// `camera` is "nir" or "plenoptic"; host_start_ns the host time of the bench's t = 0.
DeviceClock camera_clock(const ScenarioOptions& scenario, const std::string& camera, int64_t host_start_ns);

// Rotation of the fixture / patch (tool frame in the world) at time t; the
// identity on the ideal preset.
Eigen::Matrix3d tool_rotation(const ScenarioOptions& scenario, const Eigen::Matrix3d& world_R_plenoptic,
                              double t_s);

// One marker as built: its dome's base centre (tool frame, the nominal
// layout plus its deviation), radius and relative brightness.
struct BuiltMarker {
    Eigen::Vector3d offset_mm{0, 0, 0};  // from the nominal position (x, y on the plate, z up)
    double radius_factor = 1.0;
    double brightness_factor = 1.0;
};
std::vector<BuiltMarker> built_markers(const ScenarioOptions& scenario, int count);

// The NIR lens as it is: the plumb-bob model of the rig's camera plus a 6th
// order term and thin-prism distortion (x_d += s1 r^2, y_d += s3 r^2).
class NirLens {
public:
    NirLens() = default;
    NirLens(const geometry::PinholeCamera& camera, const ScenarioOptions& scenario);
    bool project(const Eigen::Vector3d& point_camera_mm, Eigen::Vector2d& pixel) const;
    // Undistorted normalised coordinates (x/z, y/z) of a pixel (iterative).
    Eigen::Vector2d normalised(const Eigen::Vector2d& pixel) const;
    // Natural vignetting at a pixel: cos^4 of the field angle (1 when off).
    double vignetting(double x_px, double y_px) const;
    // Depth-of-field blur of a point at depth z: the circle of confusion's
    // diameter on the sensor (thin lens), px.
    double defocus_diameter_px(double z_mm) const;
    const geometry::PinholeCamera& camera() const { return camera_; }

private:
    Eigen::Vector2d distort(const Eigen::Vector2d& xn) const;
    geometry::PinholeCamera camera_;
    double s1_ = 0, s3_ = 0, k3_ = 0;
    bool vignetting_ = false;
    double aperture_mm_ = 0, focus_mm_ = 0, focal_mm_ = 0, pixel_mm_ = 0;
};

// Per-pixel fixed pattern of one NIR sensor (the same in every frame of one
// camera): photo-response gain (1 + PRNU) and dark signal rate (e-/s, with
// DSNU and hot pixels); dead pixels have gain 0.
struct SensorPattern {
    std::vector<float> gain;
    std::vector<float> dark_e_s;
    size_t hot = 0, dead = 0;
};
SensorPattern sensor_pattern(const ScenarioOptions& scenario, int width, int height);

// The occlusion layer's thickness over the surface (tool frame x, y), relative to its mean: 1 + v f,
// f a sum of 6 plane waves of the seed (unit variance; wavelengths 0.7-1.4 x the feature size, random
// directions and phases), moving with the blood's flow (still for tissue); at least 0.1. The layer's
// transmission there is T^ratio and its scatter blur blur x ratio. 1 everywhere on the ideal preset
// and without a blood or tissue layer.
class LayerFilm {
public:
    LayerFilm() = default;
    explicit LayerFilm(const ScenarioOptions& scenario);
    bool active() const { return !waves_.empty(); }
    // The thickness ratio at (x, y) and time t, and (optionally) its gradient per mm.
    double ratio(double x_mm, double y_mm, double t_s, Eigen::Vector2d* gradient_per_mm = nullptr) const;
    Eigen::Vector2d flow_mm_s() const { return flow_; }

private:
    struct Wave {
        Eigen::Vector2d k;  // rad / mm
        double phase;
    };
    std::vector<Wave> waves_;
    double variation_ = 0.0;
    Eigen::Vector2d flow_{0, 0};
};

// Mean relative intensity of the operating lights over an exposure starting
// at t0: 1 + m (sin(w t1) - sin(w t0)) / (w T), w = 2 pi f.
double flicker_factor(const ScenarioOptions& scenario, double t0_s, double exposure_s);

// Sub-step times of an exposure centred on t_mid, fine enough that no point
// moving at `image_speed_px_s` travels more than blur_step_px between two
// (one step, t_mid, on the ideal preset or for a still scene).
std::vector<double> exposure_substeps(const ScenarioOptions& scenario, double t_mid_s, double exposure_s,
                                      double image_speed_px_s);

}  // namespace nirtrack::sim
