#include "nirtrack/sim/plenoptic_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nirtrack::sim {

namespace {
constexpr double kTableBelowMm = 40.0;
constexpr double kBlurStepMm = 0.25;  // motion blur: sub-steps of at most this much travel
constexpr int kMaxBlurSteps = 3;
constexpr double kLightDn = 200.0;  // white Lambertian surface at reference settings
constexpr double kRefExposureUs = 20000.0;
constexpr double kRefGain = PlenopticRenderer::kReferenceGain;
constexpr double kDnPerE = PlenopticRenderer::kDnPerElectron;  // at the reference gain

// Vignetting across a micro-image (cos^4-like roll-off to the rim).
float micro_vignette(double rho_over_radius) {
    if (rho_over_radius >= 1.0) return 0.0f;
    const double c = 1.0 - rho_over_radius * rho_over_radius;
    return static_cast<float>(0.35 + 0.65 * c * c);
}
}  // namespace

PlenopticRenderer::PlenopticRenderer(const ScenarioOptions& scenario, const Rig& rig)
    : scenario_(scenario),
      rig_(rig),
      noise_(static_cast<uint64_t>(scenario.seed) * 131 + 7),
      plate_texture_(static_cast<uint64_t>(scenario.seed) + 202, 1024, 64.0, 3.0),
      table_texture_(static_cast<uint64_t>(scenario.seed) + 303, 512, 256.0, 8.0) {
    const auto& g = rig_.plenoptic;
    if (static_cast<int64_t>(g.sensor_width_px) * g.sensor_height_px > 2'000'000) return;  // full: on the fly
    rays_.resize(static_cast<size_t>(g.sensor_width_px) * g.sensor_height_px);
    for (int y = 0; y < g.sensor_height_px; ++y) {
        for (int x = 0; x < g.sensor_width_px; ++x) {
            PixelRay& r = rays_[static_cast<size_t>(y) * g.sensor_width_px + x];
            int i, j;
            const Eigen::Vector2d px(x, y);
            if (!g.nearest_lens(px, i, j)) {
                r.vignette = 0;
                continue;
            }
            const double rho =
                (px - g.micro_image_center_px(i, j)).norm() / (0.5 * g.micro_image_diameter_px);
            r.vignette = micro_vignette(rho);
            if (r.vignette == 0) continue;
            Eigen::Vector3d o, d;
            g.pixel_ray(px, i, j, o, d);
            const Eigen::Vector3d ow = rig_.world_T_plenoptic * o;
            const Eigen::Vector3d dw = rig_.world_T_plenoptic.linear() * d;
            r = {static_cast<float>(ow.x()),
                 static_cast<float>(ow.y()),
                 static_cast<float>(ow.z()),
                 static_cast<float>(dw.x()),
                 static_cast<float>(dw.y()),
                 static_cast<float>(dw.z()),
                 r.vignette};
        }
    }
}

float PlenopticRenderer::shade(const SceneState& scene, const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& dir, double* hit_z) const {
    double best_t = std::numeric_limits<double>::max();
    float albedo = 0.0f;
    // Shaft (cylinder along its axis direction), in front of everything.
    if (scene.shaft_present) {
        const Eigen::Vector3d a = scene.shaft_direction_world.normalized();
        const Eigen::Vector3d w0 = origin - scene.shaft_point_world;
        const Eigen::Vector3d dp = dir - dir.dot(a) * a, wp = w0 - w0.dot(a) * a;
        const double A = dp.squaredNorm(), B = 2 * dp.dot(wp),
                     C = wp.squaredNorm() - scene.shaft_radius_mm * scene.shaft_radius_mm;
        const double disc = B * B - 4 * A * C;
        if (A > 1e-12 && disc >= 0) {
            const double t = (-B - std::sqrt(disc)) / (2 * A);
            if (t > 0 && t < best_t) {
                best_t = t;
                albedo = 0.12f;
            }
        }
    }
    // Board.
    if (scene.board_visible) {
        const Transform& board_T_world = frame_.board_T_world;
        const Eigen::Vector3d o = board_T_world * origin, d = board_T_world.linear() * dir;
        if (std::abs(d.z()) > 1e-9) {
            const double t = -o.z() / d.z();
            const Eigen::Vector3d p = o + t * d;
            if (t > 0 && t < best_t && std::abs(p.x()) <= 27.5 && std::abs(p.y()) <= 25.0) {
                best_t = t;
                const int cx = static_cast<int>(std::floor((p.x() + 27.5) / 5.0));
                const int cy = static_cast<int>(std::floor((p.y() + 25.0) / 5.0));
                albedo = ((cx + cy) & 1)
                             ? 0.06f
                             : 0.92f * (1.0f - static_cast<float>(scenario_.board_speckle) *
                                                   plate_texture_.sample(p.x() + 211.0, p.y() + 97.0));
            }
        }
    }
    if (best_t == std::numeric_limits<double>::max()) {
        // Fixture plate / tissue surface (height field in the tool frame).
        const Transform& tool_T_world = frame_.tool_T_world;
        const Eigen::Vector3d o = tool_T_world * origin, d = tool_T_world.linear() * dir;
        if (d.z() < -1e-9) {
            double t = -o.z() / d.z();
            // Newton iterations on z(t) - h(x(t), y(t)) = 0 (the smooth surface; the domes below).
            for (int it = 0; it < 4 && frame_.tissue; ++it) {
                const Eigen::Vector3d p = o + t * d;
                double hx = 0, hy = 0;
                const double f = p.z() - frame_.surface.height(p.x(), p.y(), hx, hy);
                const double df = d.z() - hx * d.x() - hy * d.y();
                if (std::abs(df) < 1e-12) break;
                t -= f / df;
                if (std::abs(f) < 1e-4) break;  // converged (quadratically): the next step is < 1e-7 mm
            }
            Eigen::Vector3d p = o + t * d;
            if (std::abs(p.x()) <= kPlateHalfMm && std::abs(p.y()) <= kPlateHalfMm) {
                albedo = 0.25f + 0.5f * plate_texture_.sample(p.x(), p.y());
                // Marker domes: sphere caps of radius r on the surface.
                for (size_t k = 0; k < frame_.markers_tool.size(); ++k) {
                    const Eigen::Vector3d& c = frame_.markers_tool[k];
                    const double r = frame_.marker_radii_mm[k];
                    const Eigen::Vector3d oc = o - c;
                    const double b = oc.dot(d), cc = oc.squaredNorm() - r * r;
                    const double disc = b * b - cc;
                    if (disc < 0) continue;
                    const double tm = -b - std::sqrt(disc);
                    if (tm > 0 && tm <= t + 1e-6) {
                        t = tm;
                        p = o + t * d;
                        // Translucent whitish dome, with a little texture.
                        albedo = 0.8f + 0.15f * plate_texture_.sample(p.x() * 3.0, p.y() * 3.0);
                    }
                }
                best_t = t;
            } else {
                const double tt = (-kTableBelowMm - o.z()) / d.z();
                if (tt > 0) {
                    const Eigen::Vector3d q = o + tt * d;
                    best_t = tt;
                    albedo = 0.15f + 0.35f * table_texture_.sample(q.x(), q.y());
                }
            }
        }
    }
    if (hit_z != nullptr) {
        *hit_z = best_t == std::numeric_limits<double>::max()
                     ? std::nan("")
                     : (frame_.plenoptic_T_world * (origin + best_t * dir)).z();
    }
    return albedo;
}

bool PlenopticRenderer::pixel_ray(int x, int y, Eigen::Vector3d& o, Eigen::Vector3d& d,
                                  float& vignette) const {
    const auto& g = rig_.plenoptic;
    if (!rays_.empty()) {
        const PixelRay& r = rays_[static_cast<size_t>(y) * g.sensor_width_px + x];
        vignette = r.vignette;
        if (vignette == 0) return false;
        o = {r.ox, r.oy, r.oz};
        d = {r.dx, r.dy, r.dz};
        return true;
    }
    int i, j;
    const Eigen::Vector2d px(x, y);
    if (!g.nearest_lens(px, i, j)) return false;
    vignette =
        micro_vignette((px - g.micro_image_center_px(i, j)).norm() / (0.5 * g.micro_image_diameter_px));
    if (vignette == 0) return false;
    g.pixel_ray(px, i, j, o, d);
    o = rig_.world_T_plenoptic * o;
    d = rig_.world_T_plenoptic.linear() * d;
    return true;
}

// Per-frame constants of the scene, hoisted out of the per-pixel code.
void PlenopticRenderer::prepare_frame(const SceneState& scene) {
    frame_.tool_T_world = scene.world_T_tool.inverse();
    frame_.board_T_world = scene.world_T_board.inverse();
    frame_.plenoptic_T_world = rig_.world_T_plenoptic.inverse();
    frame_.tissue = scenario_.scene_kind == "tissue";
    frame_.surface = TissueSurface(scenario_, scene.t_s);
    frame_.markers_tool.clear();
    frame_.marker_radii_mm.clear();
    for (const SceneMarker& m : scene.markers) {
        frame_.markers_tool.push_back(frame_.tool_T_world * m.position_world_mm);
        frame_.marker_radii_mm.push_back(m.radius_mm);
    }
}

void PlenopticRenderer::render_depth(const SceneState& scene, int width, int height, double fx, double fy,
                                     double cx, double cy, float* depth_mm, uint8_t* intensity) {
    prepare_frame(scene);
    const Eigen::Vector3d origin = rig_.world_T_plenoptic.translation();
    const Eigen::Matrix3d R = rig_.world_T_plenoptic.linear();
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const Eigen::Vector3d d = R * Eigen::Vector3d((x - cx) / fx, (y - cy) / fy, 1.0).normalized();
            double z = 0;
            const float albedo = shade(scene, origin, d, &z);
            const size_t i = static_cast<size_t>(y) * width + x;
            depth_mm[i] = static_cast<float>(z);
            if (intensity) intensity[i] = static_cast<uint8_t>(std::clamp(albedo * 255.0f, 0.0f, 255.0f));
        }
    }
}

std::vector<double> PlenopticRenderer::exposure_times(const SceneState& scene, double exposure_us) const {
    if (!realistic(scenario_) || !scenario_.realism.plenoptic_motion_blur || !(exposure_us > 0))
        return {scene.t_s};
    // The plate's corners' travel over the exposure, mm.
    const double T = 1e-6 * exposure_us;
    const Transform a = scene_at(scenario_, rig_, scene.t_s - 0.5 * T).world_T_tool;
    const Transform b = scene_at(scenario_, rig_, scene.t_s + 0.5 * T).world_T_tool;
    double travel = 0;
    for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
            const Eigen::Vector3d c(sx * kPlateHalfMm, sy * kPlateHalfMm, 0);
            travel = std::max(travel, (b * c - a * c).norm());
        }
    // Sub-steps of at most kBlurStepMm (about a bench micro-image's footprint on the scene), odd
    // so that the middle one is the exposure's middle, at most kMaxBlurSteps (the render's cost).
    const int n = travel <= kBlurStepMm
                      ? 1
                      : std::min(kMaxBlurSteps,
                                 2 * static_cast<int>(std::ceil(0.5 * (travel / kBlurStepMm - 1.0))) + 1);
    std::vector<double> times;
    for (int k = 0; k < n; ++k) times.push_back(scene.t_s + T * ((k + 0.5) / n - 0.5));
    return times;
}

void PlenopticRenderer::render(const SceneState& scene, double exposure_us, double gain, uint64_t frame_index,
                               uint8_t* out, int stride, std::vector<float>* depth_mm) {
    const auto& g = rig_.plenoptic;
    const int w = g.sensor_width_px, h = g.sensor_height_px;
    if (depth_mm) depth_mm->assign(static_cast<size_t>(w) * h, std::nanf(""));
    const double electrons_per_ref = (exposure_us / kRefExposureUs) / kDnPerE;
    const double dn_per_e = kDnPerE * gain / kRefGain;
    const uint64_t off = NoiseTable::offset_for(scenario_.seed, frame_index, 11);
    const double read2 = scenario_.read_noise_e * scenario_.read_noise_e;
    // Motion blur (realistic): the noise-free signal averaged over the exposure's sub-steps; the
    // middle one is the scene given (and the true depth's).
    const std::vector<double> times = exposure_times(scene, exposure_us);
    if (times.size() > 1) {
        signal_.assign(static_cast<size_t>(w) * h, 0.0f);
        for (size_t k = 0; k < times.size(); ++k) {
            if (2 * k + 1 == times.size()) continue;
            const SceneState sub = scene_at(scenario_, rig_, times[k]);
            prepare_frame(sub);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    Eigen::Vector3d o, d;
                    float vignette;
                    if (!pixel_ray(x, y, o, d, vignette)) continue;
                    signal_[static_cast<size_t>(y) * w + x] += shade(sub, o, d, nullptr) * vignette;
                }
        }
    }
    const float share = 1.0f / static_cast<float>(times.size());
    prepare_frame(scene);
    for (int y = 0; y < h; ++y) {
        uint8_t* row = out + static_cast<size_t>(y) * stride;
        for (int x = 0; x < w; ++x) {
            Eigen::Vector3d o, d;
            float vignette;
            if (!pixel_ray(x, y, o, d, vignette)) {
                row[x] = 0;
                continue;
            }
            double z = 0;
            float signal = shade(scene, o, d, depth_mm ? &z : nullptr) * vignette;
            if (depth_mm) (*depth_mm)[static_cast<size_t>(y) * w + x] = static_cast<float>(z);
            if (times.size() > 1) signal = (signal + signal_[static_cast<size_t>(y) * w + x]) * share;
            const double electrons = kLightDn * signal * electrons_per_ref;
            double dn = electrons * dn_per_e;
            if (scenario_.plenoptic_noise) {
                dn +=
                    noise_.at(off, static_cast<size_t>(y) * w + x) * std::sqrt(electrons + read2) * dn_per_e;
            }
            row[x] = static_cast<uint8_t>(static_cast<int>(std::clamp(dn, 0.0, 255.0) + 0.5));
        }
    }
}

}  // namespace nirtrack::sim
