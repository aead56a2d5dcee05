#include "nirtrack/sim/nir_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace nirtrack::sim {

namespace {
constexpr int kBackgroundFrames = 16;
constexpr double kOpticsSigmaPx = 0.5;
constexpr float kShaftRefDn = 12.0f;
constexpr double kPi = 3.14159265358979323846;
constexpr int kCoarse = 8;  // px between the nodes of the coarse undistortion map
constexpr int kNode = 3;    // px between the nodes of the moving surface's signal

// Separable Gaussian blur of a w x h float image, in place; zero outside. The
// rows are padded so the inner loops have no bounds checks.
void gaussian_blur(std::vector<float>& img, std::vector<float>& tmp, std::vector<float>& line, int w, int h,
                   double sigma) {
    if (sigma < 0.05) return;
    const int radius = static_cast<int>(std::ceil(3.0 * sigma));
    float k[2 * 64 + 1];
    const int r = std::min(radius, 64);
    double sum = 0;
    for (int i = -r; i <= r; ++i)
        sum += k[i + r] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
    for (int i = 0; i <= 2 * r; ++i) k[i] = static_cast<float>(k[i] / sum);
    const int pw = w + 2 * r;
    line.assign(static_cast<size_t>(std::max(pw, h + 2 * r)),
                0.0f);  // buffers reused: no allocation per frame
    tmp.assign(img.size(), 0.0f);
    for (int y = 0; y < h; ++y) {
        std::copy(img.begin() + static_cast<ptrdiff_t>(y) * w,
                  img.begin() + static_cast<ptrdiff_t>(y + 1) * w, line.begin() + r);
        for (int x = 0; x < w; ++x) {
            const float* src = &line[static_cast<size_t>(x)];
            float acc = 0;
            for (int i = 0; i <= 2 * r; ++i) acc += k[i] * src[i];
            tmp[static_cast<size_t>(y) * w + x] = acc;
        }
    }
    std::fill(line.begin(), line.end(), 0.0f);
    for (int x = 0; x < w; ++x) {
        for (int y = 0; y < h; ++y) line[static_cast<size_t>(y + r)] = tmp[static_cast<size_t>(y) * w + x];
        for (int y = 0; y < h; ++y) {
            const float* src = &line[static_cast<size_t>(y)];
            float acc = 0;
            for (int i = 0; i <= 2 * r; ++i) acc += k[i] * src[i];
            img[static_cast<size_t>(y) * w + x] = acc;
        }
    }
}
}  // namespace

NirRenderer::NirRenderer(const ScenarioOptions& scenario, const Rig& rig)
    : scenario_(scenario),
      rig_(rig),
      realistic_(realistic(scenario)),
      lens_(rig.nir, scenario),
      surface_texture_(static_cast<uint64_t>(scenario.seed) + 404, 1024, 64.0, 3.0),
      slope_x_(static_cast<uint64_t>(scenario.seed) + 505, 1024, 64.0, 1.2),
      slope_y_(static_cast<uint64_t>(scenario.seed) + 606, 1024, 64.0, 1.2),
      noise_(static_cast<uint64_t>(scenario.seed) * 31 + 1) {
    film_ = LayerFilm(scenario);
    // Static background texture in image space, mean background_dn.
    Texture tex(static_cast<uint64_t>(scenario.seed) + 101, 512, 2048.0, 300.0);
    const int w = rig_.nir.width_px, h = rig_.nir.height_px;
    if (realistic_) {
        pattern_ = sensor_pattern(scenario, w, h);
        // The micro-slopes: two textures, centred and scaled to the rms slope.
        double sum2 = 0;
        int n = 0;
        for (double y = -30; y < 30; y += 0.37)
            for (double x = -30; x < 30; x += 0.37, ++n) {
                const double a = slope_x_.sample(x, y) - 0.5, b = slope_y_.sample(x, y) - 0.5;
                sum2 += a * a + b * b;
            }
        slope_scale_ = std::tan(scenario.realism.wet_slope_deg * kPi / 180.0) / std::sqrt(sum2 / n);
        coarse_w_ = w / kCoarse + 2;
        const int coarse_h = h / kCoarse + 2;
        coarse_rays_.resize(static_cast<size_t>(coarse_w_) * coarse_h * 2);
        for (int j = 0; j < coarse_h; ++j)
            for (int i = 0; i < coarse_w_; ++i) {
                const Eigen::Vector2d xn = lens_.normalised({i * kCoarse, j * kCoarse});
                coarse_rays_[(static_cast<size_t>(j) * coarse_w_ + i) * 2] = static_cast<float>(xn.x());
                coarse_rays_[(static_cast<size_t>(j) * coarse_w_ + i) * 2 + 1] = static_cast<float>(xn.y());
            }
        // cos^4 on a 16 px grid, bilinear between (it is smooth: < 1e-5 off).
        constexpr int kStep = 16;
        const int gw = w / kStep + 2, gh = h / kStep + 2;
        std::vector<float> grid(static_cast<size_t>(gw) * gh);
        for (int j = 0; j < gh; ++j)
            for (int i = 0; i < gw; ++i)
                grid[static_cast<size_t>(j) * gw + i] =
                    static_cast<float>(lens_.vignetting(i * kStep, j * kStep));
        vignette_.resize(static_cast<size_t>(w) * h);
        for (int y = 0; y < h; ++y) {
            const int j = y / kStep;
            const float ay = static_cast<float>(y - j * kStep) / kStep;
            for (int x = 0; x < w; ++x) {
                const int i = x / kStep;
                const float ax = static_cast<float>(x - i * kStep) / kStep;
                const float* g0 = &grid[static_cast<size_t>(j) * gw + i];
                const float* g1 = g0 + gw;
                vignette_[static_cast<size_t>(y) * w + x] =
                    (1 - ay) * ((1 - ax) * g0[0] + ax * g0[1]) + ay * ((1 - ax) * g1[0] + ax * g1[1]);
            }
        }
    }
    background_ref_.resize(static_cast<size_t>(w) * h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const size_t i = static_cast<size_t>(y) * w + x;
            const float t = tex.sample(x, y);
            background_ref_[i] = static_cast<float>(scenario.background_dn * (0.55 + 0.9 * t));
            if (realistic_) background_ref_[i] *= vignette_[i];
        }
    }
}

Eigen::Vector2d NirRenderer::normalised_coarse(double x, double y) const {
    const double gx = std::clamp(x / kCoarse, 0.0, coarse_w_ - 1.001);
    const double gy = std::clamp(y / kCoarse, 0.0, coarse_rays_.size() / 2.0 / coarse_w_ - 1.001);
    const int i = static_cast<int>(gx), j = static_cast<int>(gy);
    const double ax = gx - i, ay = gy - j;
    const float* a = &coarse_rays_[(static_cast<size_t>(j) * coarse_w_ + i) * 2];
    const float* b = a + static_cast<size_t>(coarse_w_) * 2;
    return {(1 - ay) * ((1 - ax) * a[0] + ax * a[2]) + ay * ((1 - ax) * b[0] + ax * b[2]),
            (1 - ay) * ((1 - ax) * a[1] + ax * a[3]) + ay * ((1 - ax) * b[1] + ax * b[3])};
}

float NirRenderer::surface_ref(int x, int y) const {
    const size_t i = static_cast<size_t>(y) * rig_.nir.width_px + x;
    const int sx = x - surface_x0_, sy = y - surface_y0_;
    if (sx >= 0 && sy >= 0 && sx < surface_w_ && sy < surface_h_) {
        const float v = surface_ref_[static_cast<size_t>(sy) * surface_w_ + sx];
        if (!std::isnan(v)) return v;
    }
    return background_ref_[i];
}

template <typename Px>
void NirRenderer::render_surface(const SceneState& scene, double exposure_us, uint64_t frame_index, Px* out,
                                 int stride) {
    surface_w_ = surface_h_ = 0;
    if (!realistic_ || !scenario_.realism.nir_surface) return;
    const int w = rig_.nir.width_px, h = rig_.nir.height_px;
    const RealismOptions& r = scenario_.realism;
    // The surface's poses over the exposure: up to 4 of its sub-steps.
    const double T = 1e-6 * exposure_us;
    // (One pose while the surface moves less than ~2 px in the exposure: its texture blurs less
    // than the node spacing.)
    const size_t K = substeps_.size() <= 4 ? 1 : std::min<size_t>(substeps_.size(), 4);
    std::vector<Transform> tool_T_nir(K);
    double umin = w, umax = -1, vmin = h, vmax = -1;
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    for (size_t k = 0; k < K; ++k) {
        const Transform world_T_tool =
            K == 1 ? scene.world_T_tool
                   : scene_at(scenario_, rig_, scene.t_s + T * ((k + 0.5) / static_cast<double>(K) - 0.5))
                         .world_T_tool;
        tool_T_nir[k] = world_T_tool.inverse() * rig_.world_T_nir;
        for (double sx : {-1.0, 1.0})
            for (double sy : {-1.0, 1.0}) {
                Eigen::Vector2d px;
                if (!project(nir_T_world *
                                 (world_T_tool * Eigen::Vector3d(sx * kPlateHalfMm, sy * kPlateHalfMm, 0)),
                             px))
                    continue;
                umin = std::min(umin, px.x());
                umax = std::max(umax, px.x());
                vmin = std::min(vmin, px.y());
                vmax = std::max(vmax, px.y());
            }
    }
    // One node every kNode px (the texture's features are ~30 px, the glints' ~13 px), bilinear between.
    const int x0 = std::max(0, static_cast<int>(umin) - 4), y0 = std::max(0, static_cast<int>(vmin) - 4);
    const int x1 = std::min(w - 1, static_cast<int>(umax) + 4),
              y1 = std::min(h - 1, static_cast<int>(vmax) + 4);
    if (x1 <= x0 || y1 <= y0) return;
    surface_x0_ = x0;
    surface_y0_ = y0;
    surface_w_ = x1 - x0 + 1;
    surface_h_ = y1 - y0 + 1;
    const int nw = surface_w_ / kNode + 2, nh = surface_h_ / kNode + 2;
    std::vector<float>& node = surface_nodes_;
    std::vector<float>& cover = surface_cover_;
    node.assign(static_cast<size_t>(nw) * nh, 0.0f);
    cover.assign(node.size(), 0.0f);
    std::vector<float>& glint = surface_glint_;
    glint.assign(node.size(), 0.0f);
    std::vector<Eigen::Vector2f>& film_at =
        surface_points_;  // the node's point on the plate (first sub-step)
    film_at.assign(node.size(), Eigen::Vector2f::Constant(std::numeric_limits<float>::quiet_NaN()));
    const TissueSurface surface(scenario_, scene.t_s);
    const double inv_2w2 = 1.0 / (2.0 * std::pow(r.glint_width_deg * kPi / 180.0, 2));
    const double glint_cut = 12.0 / inv_2w2;  // (1 - cos) beyond which exp(-...) < 1e-5
    for (int j = 0; j < nh; ++j) {
        for (int i = 0; i < nw; ++i) {
            const Eigen::Vector2d xn = normalised_coarse(x0 + kNode * i, y0 + kNode * j);
            const Eigen::Vector3d dir(xn.x(), xn.y(), 1.0);
            double acc = 0, glint_acc = 0;
            int on = 0;
            for (size_t k = 0; k < K; ++k) {
                const Eigen::Vector3d o = tool_T_nir[k].translation(), d = tool_T_nir[k].linear() * dir;
                if (!(d.z() < -1e-9)) continue;
                double t = -o.z() / d.z();
                Eigen::Vector3d p = o + t * d;
                double hx = 0, hy = 0;
                const double height = surface.height(p.x(), p.y(), hx, hy);
                t = (height - o.z()) / d.z();  // one step onto the height field
                p = o + t * d;
                if (std::abs(p.x()) > kPlateHalfMm || std::abs(p.y()) > kPlateHalfMm) continue;
                const double ref =
                    scenario_.background_dn * (0.55 + 0.9 * surface_texture_.sample(p.x(), p.y()));
                // The film at the plate point of the exposure's middle (the last sub-step up to it).
                if (on == 0 || 2 * k <= K)
                    film_at[static_cast<size_t>(j) * nw + i] = Eigen::Vector2f(p.x(), p.y());
                // Glint: the excitation ring is at the camera, so a micro-normal facing the camera mirrors
                // it.
                const double sx = hx + slope_scale_ * (slope_x_.sample(p.x(), p.y()) - 0.5);
                const double sy = hy + slope_scale_ * (slope_y_.sample(p.x(), p.y()) - 0.5);
                const Eigen::Vector3d n = Eigen::Vector3d(-sx, -sy, 1.0).normalized();
                const double one_minus_cos = 1.0 + n.dot(d) / d.norm();
                if (one_minus_cos < glint_cut)
                    glint_acc += r.glint_peak_dn * std::exp(-2.0 * one_minus_cos * inv_2w2);
                acc += ref;
                ++on;
            }
            node[static_cast<size_t>(j) * nw + i] =
                static_cast<float>((acc + glint_acc) / K);  // glow and glints
            glint[static_cast<size_t>(j) * nw + i] = static_cast<float>(glint_acc / K);
            cover[static_cast<size_t>(j) * nw + i] = static_cast<float>(on) / static_cast<float>(K);
        }
    }
    // Under a film of varying thickness, the surface's glow passes T^(ratio - 1) of the mean film's
    // (its glints are on the film's wet top: they do not). The film's features are >= 2 mm, ~20 px:
    // it is evaluated at the exposure's middle on every other node and bilinear between.
    if (film_.active() && scene.layer_transmission > 0) {
        const double log_t = std::log(scene.layer_transmission);
        std::vector<float>& factor = surface_film_;
        factor.assign(node.size(), 1.0f);
        const auto at = [&](int i, int j) {
            const Eigen::Vector2f& q = film_at[static_cast<size_t>(j) * nw + i];
            return std::isnan(q.x())
                       ? std::numeric_limits<float>::quiet_NaN()
                       : static_cast<float>(std::exp(log_t * (film_.ratio(q.x(), q.y(), scene.t_s) - 1.0)));
        };
        for (int j = 0; j < nh; j += 2)
            for (int i = 0; i < nw; i += 2) factor[static_cast<size_t>(j) * nw + i] = at(i, j);
        for (int j = 0; j < nh; ++j)
            for (int i = 0; i < nw; ++i) {
                if (i % 2 == 0 && j % 2 == 0) continue;
                const int i0 = i & ~1, j0 = j & ~1, i1 = std::min(i0 + 2, nw - 1 - (nw - 1) % 2),
                          j1 = std::min(j0 + 2, nh - 1 - (nh - 1) % 2);
                const float fi = i1 > i0 ? (i - i0) / 2.0f : 0.0f, fj = j1 > j0 ? (j - j0) / 2.0f : 0.0f;
                const float a = factor[static_cast<size_t>(j0) * nw + i0],
                            b = factor[static_cast<size_t>(j0) * nw + i1],
                            c = factor[static_cast<size_t>(j1) * nw + i0],
                            d = factor[static_cast<size_t>(j1) * nw + i1];
                float v = (1 - fj) * ((1 - fi) * a + fi * b) + fj * ((1 - fi) * c + fi * d);
                if (std::isnan(v)) v = at(i, j);  // at the plate's edge
                factor[static_cast<size_t>(j) * nw + i] = v;
            }
        for (size_t n = 0; n < node.size(); ++n)
            if (!std::isnan(factor[n])) node[n] = (node[n] - glint[n]) * factor[n] + glint[n];
    }
    surface_ref_.assign(static_cast<size_t>(surface_w_) * surface_h_,
                        std::numeric_limits<float>::quiet_NaN());
    const uint64_t noise_offset = NoiseTable::offset_for(scenario_.seed, frame_index, 8);
    const float transmission = static_cast<float>(scene.layer_transmission);
    for (int y = y0; y <= y1; ++y) {
        const int j = (y - y0) / kNode;
        const float ay = static_cast<float>((y - y0) - kNode * j) / kNode;
        for (int x = x0; x <= x1; ++x) {
            const int i = (x - x0) / kNode;
            const float ax = static_cast<float>((x - x0) - kNode * i) / kNode;
            const size_t a = static_cast<size_t>(j) * nw + i, b = a + nw;
            const float c = (1 - ay) * ((1 - ax) * cover[a] + ax * cover[a + 1]) +
                            ay * ((1 - ax) * cover[b] + ax * cover[b + 1]);
            if (c <= 0.0f) continue;
            const float v = (1 - ay) * ((1 - ax) * node[a] + ax * node[a + 1]) +
                            ay * ((1 - ax) * node[b] + ax * node[b + 1]);
            const size_t p = static_cast<size_t>(y) * w + x;
            // Where the surface covered the pixel only part of the exposure, the static scene the rest.
            const float ref = (v + (1.0f - c) * background_ref_[p] / vignette_[p]) * vignette_[p];
            surface_ref_[static_cast<size_t>(y - y0) * surface_w_ + (x - x0)] = ref;
            out[static_cast<size_t>(y) * stride + x] =
                static_cast<Px>(noisy_at(ref * transmission, p, noise_.at(noise_offset, p)));
        }
    }
}

void NirRenderer::layer_ramp(const SceneState& scene, const SceneMarker& m, double log_t, double dx0,
                             double dy0, int ww) {
    // The ratio's gradient from the tool's plane (per mm) to the image (per px): g_px = J^-T g_mm,
    // J the image's px per mm along the tool's x and y at the marker.
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    Eigen::Vector2d c, ax, ay;
    const Eigen::Matrix3d R = scene.world_T_tool.linear();
    constexpr double kStep = 0.2;  // mm
    if (!project(nir_T_world * m.position_world_mm, c) ||
        !project(nir_T_world * (m.position_world_mm + kStep * R.col(0)), ax) ||
        !project(nir_T_world * (m.position_world_mm + kStep * R.col(1)), ay))
        return;
    Eigen::Matrix2d J;
    J.col(0) = (ax - c) / kStep;
    J.col(1) = (ay - c) / kStep;
    if (std::abs(J.determinant()) < 1e-9) return;
    const Eigen::Vector2d g = log_t * (J.inverse().transpose() * m.layer_gradient_per_mm);
    for (int y = 0; y < ww; ++y)
        for (int x = 0; x < ww; ++x) {
            const double e = std::clamp(g.x() * (dx0 + x) + g.y() * (dy0 + y), -0.7, 0.7);
            window_[static_cast<size_t>(y) * ww + x] *= static_cast<float>(std::exp(e));
        }
}

bool NirRenderer::project(const Eigen::Vector3d& p, Eigen::Vector2d& pixel) const {
    return realistic_ ? lens_.project(p, pixel) : rig_.nir.project(p, pixel);
}

float NirRenderer::noisy_at(float ref_dn, size_t i, float n, float ambient_scale) const {
    const RealismOptions& r = scenario_.realism;
    const double g = pattern_.gain[i];
    double e = std::max(0.0, static_cast<double>(ref_dn)) * electrons_per_ref_dn_ * g +
               r.ambient_dn * ambient_scale * electrons_per_ref_dn_ * vignette_[i] * g +
               pattern_.dark_e_s[i] * exposure_s_;
    if (scenario_.nir_noise) e += n * std::sqrt(e + r.read_noise_e * r.read_noise_e);
    e = std::min(e, r.full_well_e);
    return static_cast<float>(static_cast<int>(std::clamp(e * dn_per_e_, 0.0, max_dn_) + 0.5));
}

double NirRenderer::marker_image_speed(const SceneState& scene, double exposure_us) const {
    const double T = 1e-6 * exposure_us;
    if (!(T > 0)) return 0.0;
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    const SceneState a = scene_at(scenario_, rig_, scene.t_s - 0.5 * T);
    const SceneState b = scene_at(scenario_, rig_, scene.t_s + 0.5 * T);
    double fastest = 0;
    for (size_t k = 0; k < a.markers.size() && k < b.markers.size(); ++k) {
        Eigen::Vector2d pa, pm, pb;
        const SceneMarker* mid = nullptr;
        for (const SceneMarker& m : scene.markers)
            if (m.id == a.markers[k].id) mid = &m;
        if (!mid || !project(nir_T_world * a.markers[k].position_world_mm, pa) ||
            !project(nir_T_world * mid->position_world_mm, pm) ||
            !project(nir_T_world * b.markers[k].position_world_mm, pb))
            continue;
        fastest = std::max(fastest, ((pm - pa).norm() + (pb - pm).norm()) / T);
    }
    // The surface's corners (it moves whether or not markers are on it).
    if (scenario_.realism.nir_surface) {
        for (double sx : {-1.0, 1.0}) {
            for (double sy : {-1.0, 1.0}) {
                const Eigen::Vector3d corner(sx * kPlateHalfMm, sy * kPlateHalfMm, 0);
                Eigen::Vector2d pa, pm, pb;
                if (project(nir_T_world * (a.world_T_tool * corner), pa) &&
                    project(nir_T_world * (scene.world_T_tool * corner), pm) &&
                    project(nir_T_world * (b.world_T_tool * corner), pb))
                    fastest = std::max(fastest, ((pm - pa).norm() + (pb - pm).norm()) / T);
            }
        }
    }
    return fastest;
}

void NirRenderer::realistic_dome(const SceneMarker& marker, int x0, int y0, int ww) {
    window_.assign(static_cast<size_t>(ww) * ww, 0.0f);
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    const size_t steps = std::max<size_t>(1, substeps_.size());
    const int S = steps > 4 ? 2 : 4;  // samples per pixel side (motion sub-steps also smooth)
    const double weight = 1.0 / (static_cast<double>(steps) * S * S);
    for (size_t k = 0; k < steps; ++k) {
        const SceneMarker* m = &marker;
        if (steps > 1) {
            m = nullptr;
            for (const SceneMarker& c : substep_markers_[k])
                if (c.id == marker.id) m = &c;
            if (!m) continue;
        }
        const Eigen::Vector3d p = nir_T_world * m->position_world_mm;
        const Eigen::Vector3d n = (nir_T_world.linear() * m->normal_world).normalized();
        const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
        Eigen::Vector2d c, ca, cb;
        constexpr double h = 0.01;  // mm
        if (!project(p, c) || !project(p + h * e1, ca) || !project(p + h * e2, cb)) continue;
        Eigen::Matrix2d J;  // base-plane mm -> px, at the dome
        J.col(0) = (ca - c) / h;
        J.col(1) = (cb - c) / h;
        if (std::abs(J.determinant()) < 1e-9) continue;
        const Eigen::Matrix2d Ji = J.inverse();
        const Eigen::Vector3d v = -p.normalized();  // towards the camera
        const double vx = v.dot(e1), vy = v.dot(e2), vz = v.dot(n);
        if (vz <= 1e-3) continue;  // edge-on or from behind
        const double r = m->radius_mm, r2 = r * r, inv_r = 1.0 / r;
        // The footprint: points of the plane whose line of sight meets the dome.
        const double reach_px = J.norm() * r * (1.0 + std::hypot(vx, vy) / vz) + 1.0;
        const int from_x = std::max(0, static_cast<int>(std::floor(c.x() - reach_px)) - x0);
        const int to_x = std::min(ww - 1, static_cast<int>(std::ceil(c.x() + reach_px)) - x0);
        const int from_y = std::max(0, static_cast<int>(std::floor(c.y() - reach_px)) - y0);
        const int to_y = std::min(ww - 1, static_cast<int>(std::ceil(c.y() + reach_px)) - y0);
        for (int y = from_y; y <= to_y; ++y) {
            for (int x = from_x; x <= to_x; ++x) {
                double acc = 0;
                for (int sy = 0; sy < S; ++sy) {
                    const double dy = (y0 + y) + (sy + 0.5) / S - 0.5 - c.y();
                    for (int sx = 0; sx < S; ++sx) {
                        const double dx = (x0 + x) + (sx + 0.5) / S - 0.5 - c.x();
                        const double a = Ji(0, 0) * dx + Ji(0, 1) * dy, b = Ji(1, 0) * dx + Ji(1, 1) * dy;
                        // Chord of the line (a, b, 0) + s v through the hemisphere |q| <= r, z >= 0.
                        const double bv = a * vx + b * vy;
                        const double disc = bv * bv - (a * a + b * b - r2);
                        if (disc <= 0) continue;
                        const double sq = std::sqrt(disc);
                        const double chord = (-bv + sq) - std::max(-bv - sq, 0.0);
                        if (chord > 0) acc += chord * inv_r;
                    }
                }
                window_[static_cast<size_t>(y) * ww + x] += static_cast<float>(acc * weight);
            }
        }
    }
}

float NirRenderer::noisy(float mean_ref_dn, float n) const {
    // mean_ref_dn: reference signal; returns the DN after exposure/gain and noise.
    const double electrons = std::max(0.0, static_cast<double>(mean_ref_dn)) * electrons_per_ref_dn_;
    double dn = electrons * dn_per_e_;
    if (scenario_.nir_noise) {
        const double sigma_e = std::sqrt(electrons + scenario_.read_noise_e * scenario_.read_noise_e);
        dn += n * sigma_e * dn_per_e_;
    }
    return static_cast<float>(static_cast<int>(std::clamp(dn, 0.0, max_dn_) + 0.5));
}

void NirRenderer::prepare_background(double exposure_us, double gain, double transmission, int bits) {
    if (exposure_us != cached_exposure_ || gain != cached_gain_ || transmission != cached_transmission_ ||
        bits != cached_bits_) {
        cached_exposure_ = exposure_us;
        cached_gain_ = gain;
        cached_transmission_ = transmission;
        cached_bits_ = bits;
        // A 12-bit readout: the same converter, 16 codes for each of the 8-bit readout's.
        dn_scale_ = bits == 12 ? 16.0 : 1.0;
        max_dn_ = bits == 12 ? 4095.0 : 255.0;
        dn_per_e_ = scenario_.dn_per_e_at_gain_40 * gain / 40.0 * dn_scale_;
        electrons_per_ref_dn_ = (exposure_us / 50000.0) / scenario_.dn_per_e_at_gain_40;
        signal_scale_ = (exposure_us / 50000.0) * (gain / 40.0);
        exposure_s_ = 1e-6 * exposure_us;
        const int frames = scenario_.nir_noise ? kBackgroundFrames : 1;
        background_frames_.assign(frames, {});
        background_frames12_.assign(frames, {});
        valid_background_frames_ = 0;
    }
    // Re-noise one realisation per call, so a change of exposure or gain (an
    // auto-exposure loop) costs one realisation per frame, not a stall.
    if (valid_background_frames_ < background_frames_.size()) {
        const size_t f = valid_background_frames_;
        const size_t n = background_ref_.size();
        // 8-bit realisations as bytes (copied as they are into a Mono8 frame), 12-bit ones as words.
        uint8_t* dst8 = nullptr;
        uint16_t* dst16 = nullptr;
        if (cached_bits_ == 8) {
            background_frames_[f].resize(n);
            dst8 = background_frames_[f].data();
        } else {
            background_frames12_[f].resize(n);
            dst16 = background_frames12_[f].data();
        }
        const float max_dn = static_cast<float>(max_dn_);
        // Same arithmetic as noisy(), in float and branch-free so it vectorises.
        const float e_per_ref = static_cast<float>(electrons_per_ref_dn_ * cached_transmission_);
        const float k = static_cast<float>(dn_per_e_);
        const float read2 = static_cast<float>(scenario_.read_noise_e * scenario_.read_noise_e);
        const float noise_on = scenario_.nir_noise ? 1.0f : 0.0f;
        const float* noise = noise_.contiguous(NoiseTable::offset_for(scenario_.seed, f, 1), n);
        const float* ref = background_ref_.data();
        if (realistic_) {
            // noisy_at() in float and branch-free: one realisation in ~5 ms instead of ~30, so the
            // frames after an exposure change still fit the camera's period with their transfer.
            const RealismOptions& r = scenario_.realism;
            const float epr = static_cast<float>(electrons_per_ref_dn_);
            const float tr = static_cast<float>(cached_transmission_);
            const float ambient_e = static_cast<float>(r.ambient_dn * electrons_per_ref_dn_);
            const float dark_s = static_cast<float>(exposure_s_);
            const float read2_r = static_cast<float>(r.read_noise_e * r.read_noise_e);
            const float well = static_cast<float>(r.full_well_e);
            const float* gain_i = pattern_.gain.data();
            const float* dark_i = pattern_.dark_e_s.data();
            const float* vig = vignette_.data();
            const auto realise = [&](auto* dst) {
                for (size_t i = 0; i < n; ++i) {
                    float e = std::max(ref[i] * tr, 0.0f) * epr * gain_i[i] + ambient_e * vig[i] * gain_i[i] +
                              dark_i[i] * dark_s;
                    e += noise_on * noise[i] * std::sqrt(e + read2_r);
                    e = std::min(e, well);
                    const float dn = std::min(std::max(e * k, 0.0f), max_dn);
                    dst[i] = static_cast<std::remove_pointer_t<decltype(dst)>>(dn + 0.5f);
                }
            };
            if (dst8)
                realise(dst8);
            else
                realise(dst16);
            ++valid_background_frames_;
            return;
        }
        const auto realise = [&](auto* dst) {
            for (size_t i = 0; i < n; ++i) {
                const float e = ref[i] * e_per_ref;
                float dn = e * k + noise_on * noise[i] * std::sqrt(e + read2) * k;
                dn = std::min(std::max(dn, 0.0f), max_dn);
                dst[i] = static_cast<std::remove_pointer_t<decltype(dst)>>(dn + 0.5f);
            }
        };
        if (dst8)
            realise(dst8);
        else
            realise(dst16);
        ++valid_background_frames_;
    }
}

NirFrameTruth NirRenderer::render(const SceneState& scene, double exposure_us, double gain,
                                  uint64_t frame_index, uint8_t* out, int stride) {
    return render_frame(scene, exposure_us, gain, frame_index, out, stride, 8);
}

NirFrameTruth NirRenderer::render12(const SceneState& scene, double exposure_us, double gain,
                                    uint64_t frame_index, uint16_t* out, int stride_px) {
    return render_frame(scene, exposure_us, gain, frame_index, out, stride_px, 12);
}

template <typename Px>
NirFrameTruth NirRenderer::render_frame(const SceneState& scene, double exposure_us, double gain,
                                        uint64_t frame_index, Px* out, int stride, int bits) {
    const int w = rig_.nir.width_px, h = rig_.nir.height_px;
    const double transmission = scene.layer_transmission;
    prepare_background(exposure_us, gain, transmission, bits);
    const int max_px = static_cast<int>(max_dn_);
    // Background: each row from one of the pre-noised realisations.
    const uint64_t row_seed = NoiseTable::offset_for(scenario_.seed, frame_index, 2);
    for (int y = 0; y < h; ++y) {
        const size_t f = (row_seed + static_cast<uint64_t>(y) * 0x9e3779b97f4a7c15ULL) >> 60;
        const size_t row = static_cast<size_t>(y) * w, k = f % valid_background_frames_;
        if constexpr (std::is_same_v<Px, uint8_t>)
            std::memcpy(out + static_cast<size_t>(y) * stride, background_frames_[k].data() + row, w);
        else
            std::memcpy(out + static_cast<size_t>(y) * stride, background_frames12_[k].data() + row,
                        w * sizeof(Px));
    }
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    const uint64_t marker_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 3);
    // The DN of pixel i for a reference signal that the vignetting has not dimmed yet.
    const auto pixel_dn = [&](float ref, size_t i, float n) {
        return realistic_ ? noisy_at(ref * vignette_[i], i, n) : noisy(ref, n);
    };
    // Motion blur: the markers at each sub-step of the exposure.
    substeps_.clear();
    substep_markers_.clear();
    if (realistic_) {
        substeps_ = exposure_substeps(scenario_, scene.t_s, 1e-6 * exposure_us,
                                      marker_image_speed(scene, exposure_us));
        if (substeps_.size() > 1)
            for (double ts : substeps_) substep_markers_.push_back(scene_at(scenario_, rig_, ts).markers);
        render_surface(scene, exposure_us, frame_index, out, stride);
    }

    // Shaft in the image: a line with a projected radius.
    bool shaft = false;
    Eigen::Vector2d sa, sb;
    double shaft_r_px = 0;
    if (scene.shaft_present) {
        const Eigen::Vector3d p0 = nir_T_world * scene.shaft_point_world;
        const Eigen::Vector3d p1 =
            nir_T_world * (scene.shaft_point_world + scene.shaft_direction_world * 40.0);
        if (project(p0, sa) && project(p1, sb) && (sb - sa).norm() > 1e-6) {
            shaft = true;
            shaft_r_px = rig_.nir.fx_px * scene.shaft_radius_mm / p0.z();
        }
    }
    auto shaft_distance = [&](const Eigen::Vector2d& p) {
        const Eigen::Vector2d d = (sb - sa).normalized();
        const Eigen::Vector2d q = p - sa;
        return std::abs(d.x() * q.y() - d.y() * q.x());
    };

    // A cover (splash, fold) in the image: the disc's outline projected as a
    // polygon, or the edge as a line with the covered side's sign.
    const bool cover = scene.cover != SceneState::Cover::kNone;
    std::vector<Eigen::Vector2d> outline;
    Eigen::Vector2d edge_a(0, 0), edge_b(0, 0);
    double covered_sign = 1.0;
    if (scene.cover == SceneState::Cover::kDisc) {
        const Eigen::Vector3d n = scene.cover_normal_world.normalized();
        const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
        for (int k = 0; k < 48; ++k) {
            const double a = 2 * 3.14159265358979323846 * k / 48;
            Eigen::Vector2d px;
            const Eigen::Vector3d p =
                scene.cover_point_world + scene.cover_radius_mm * (std::cos(a) * e1 + std::sin(a) * e2);
            if (project(nir_T_world * p, px)) outline.push_back(px);
        }
    } else if (scene.cover == SceneState::Cover::kHalfPlane) {
        Eigen::Vector2d inside;
        project(nir_T_world * (scene.cover_point_world - 40.0 * scene.cover_along_world), edge_a);
        project(nir_T_world * (scene.cover_point_world + 40.0 * scene.cover_along_world), edge_b);
        project(nir_T_world * (scene.cover_point_world - 10.0 * scene.cover_axis_world), inside);
        const Eigen::Vector2d d = edge_b - edge_a;
        covered_sign =
            (d.x() * (inside.y() - edge_a.y()) - d.y() * (inside.x() - edge_a.x())) >= 0 ? 1.0 : -1.0;
    }
    const auto covered = [&](double x, double y) {
        if (scene.cover == SceneState::Cover::kDisc) {
            bool in = false;  // even-odd rule
            for (size_t i = 0, j = outline.size() - 1; i < outline.size(); j = i++) {
                const Eigen::Vector2d &a = outline[i], &b = outline[j];
                if ((a.y() > y) != (b.y() > y) && x < (b.x() - a.x()) * (y - a.y()) / (b.y() - a.y()) + a.x())
                    in = !in;
            }
            return in && outline.size() >= 3;
        }
        if (scene.cover == SceneState::Cover::kHalfPlane) {
            const Eigen::Vector2d d = edge_b - edge_a;
            return covered_sign * (d.x() * (y - edge_a.y()) - d.y() * (x - edge_a.x())) >= 0;
        }
        return false;
    };
    // Blood reflects less than tissue: the background under a splash is darker.
    if (scene.cover == SceneState::Cover::kDisc && scene.cover_background_factor < 1.0 &&
        outline.size() >= 3) {
        double umin = w, umax = 0, vmin = h, vmax = 0;
        for (const Eigen::Vector2d& p : outline) {
            umin = std::min(umin, p.x());
            umax = std::max(umax, p.x());
            vmin = std::min(vmin, p.y());
            vmax = std::max(vmax, p.y());
        }
        const float f = static_cast<float>(scene.cover_background_factor);
        const uint64_t cover_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 7);
        for (int y = std::max(0, static_cast<int>(vmin)); y <= std::min(h - 1, static_cast<int>(vmax) + 1);
             ++y) {
            for (int x = std::max(0, static_cast<int>(umin));
                 x <= std::min(w - 1, static_cast<int>(umax) + 1); ++x) {
                if (!covered(x, y)) continue;
                Px& px = out[static_cast<size_t>(y) * stride + x];
                const size_t i = static_cast<size_t>(y) * w + x;
                if (realistic_)  // the light it reflects is darker, not the dark signal
                    px = static_cast<Px>(noisy_at(surface_ref(x, y) * static_cast<float>(transmission) * f, i,
                                                  noise_.at(cover_noise, i), f));
                else
                    px = static_cast<Px>(std::lround(px * f));
            }
        }
    }

    NirFrameTruth truth;
    for (const SceneMarker& m : scene.markers) {
        MarkerTruth mt;
        mt.id = m.id;
        mt.position_nir_mm = nir_T_world * m.position_world_mm;
        mt.in_view = project(mt.position_nir_mm, mt.pixel) && mt.pixel.x() >= 0 && mt.pixel.y() >= 0 &&
                     mt.pixel.x() <= w - 1 && mt.pixel.y() <= h - 1;
        if (!mt.in_view) {
            mt.visibility = 0;
            truth.markers.push_back(mt);
            continue;
        }
        const double z = mt.position_nir_mm.z();
        const double r_px = rig_.nir.fx_px * (realistic_ ? m.radius_mm : scenario_.marker_radius_mm) / z;
        // Share of the dome's disk under the cover (golden-angle samples): its light is dimmed
        // there, per pixel, and blurred by the cover's scatter in proportion.
        double cover_share = 0;
        if (cover) {
            int in = 0;
            for (int k = 0; k < 64; ++k) {
                const double a = k * 2.399963, rr = r_px * std::sqrt((k + 0.5) / 64.0);
                if (covered(mt.pixel.x() + rr * std::cos(a), mt.pixel.y() + rr * std::sin(a))) ++in;
            }
            cover_share = in / 64.0;
        }
        const double blur_mm =
            std::hypot(scene.layer_blur_mm * m.layer_ratio, cover_share * scene.cover_blur_mm);
        const double blur_px = rig_.nir.fx_px * blur_mm / z;
        // Depth of field (realistic): the circle of confusion as a Gaussian of
        // the same second moment (a uniform disc of diameter c: sigma c / 4).
        const double defocus_px = realistic_ ? 0.25 * lens_.defocus_diameter_px(z) : 0.0;
        const double sigma =
            std::sqrt(kOpticsSigmaPx * kOpticsSigmaPx + blur_px * blur_px + defocus_px * defocus_px);
        // Realistic: the window also holds the streak and the oblique dome.
        double reach_px = r_px;
        if (realistic_) {
            reach_px = 2.0 * r_px;  // a dome on a surface tilted by up to 60 degrees
            for (const auto& markers : substep_markers_) {
                for (const SceneMarker& c : markers) {
                    Eigen::Vector2d px;
                    if (c.id == m.id && project(nir_T_world * c.position_world_mm, px))
                        reach_px = std::max(reach_px, (px - mt.pixel).norm() + 2.0 * r_px);
                }
            }
        }
        const int half = static_cast<int>(std::ceil(reach_px + 3.0 * sigma + 2.0));
        const int x0 = static_cast<int>(std::floor(mt.pixel.x())) - half;
        const int y0 = static_cast<int>(std::floor(mt.pixel.y())) - half;
        const int ww = 2 * half + 2;
        if (realistic_) realistic_dome(m, x0, y0, ww);
        window_.resize(static_cast<size_t>(ww) * ww);
        if (!realistic_) window_.assign(static_cast<size_t>(ww) * ww, 0.0f);
        // Pixel-integrated dome, 4 x 4 samples per pixel (only where it is).
        const double inv_r2 = 1.0 / (r_px * r_px);
        const int dome_from = std::max(0, half - static_cast<int>(std::ceil(r_px)) - 2);
        const int dome_to = std::min(ww - 1, half + static_cast<int>(std::ceil(r_px)) + 2);
        for (int y = dome_from; y <= dome_to && !realistic_; ++y) {
            for (int x = dome_from; x <= dome_to; ++x) {
                double acc = 0;
                for (int sy = 0; sy < 4; ++sy) {
                    const double dy = (y0 + y) + (sy + 0.5) / 4.0 - 0.5 - mt.pixel.y();
                    for (int sx = 0; sx < 4; ++sx) {
                        const double dx = (x0 + x) + (sx + 0.5) / 4.0 - 0.5 - mt.pixel.x();
                        const double rho2 = (dx * dx + dy * dy) * inv_r2;
                        if (rho2 < 1.0) acc += std::sqrt(1.0 - rho2);
                    }
                }
                window_[static_cast<size_t>(y) * ww + x] = static_cast<float>(acc / 16.0);
            }
        }
        gaussian_blur(window_, scratch_, line_, ww, ww, sigma);
        // The layer's thickness across the marker (realistic): its light leaves through T^ratio,
        // linearised over the window (the film's features are ~3 mm, the dome 2.5 mm).
        if (realistic_ && transmission > 0 && transmission < 1 && m.layer_gradient_per_mm.squaredNorm() > 0)
            layer_ramp(scene, m, std::log(transmission), x0 - mt.pixel.x(), y0 - mt.pixel.y(), ww);
        const double amplitude = scenario_.marker_peak_dn * m.brightness *
                                 std::pow(transmission, m.layer_ratio) *
                                 (realistic_ ? lens_.vignetting(mt.pixel.x(), mt.pixel.y()) : 1.0);
        float peak = 0;
        for (float v : window_) peak = std::max(peak, v);
        mt.peak_dn = std::min(255.0, peak * amplitude * signal_scale_);  // on the 8-bit scale
        // Visibility: share of the dome's disk not under the shaft.
        if (shaft) {
            int under_shaft = 0, total = 0;
            for (int k = 0; k < 64; ++k) {
                const double a = k * 2.399963, rr = r_px * std::sqrt((k + 0.5) / 64.0);
                const Eigen::Vector2d p = mt.pixel + rr * Eigen::Vector2d(std::cos(a), std::sin(a));
                ++total;
                if (shaft_distance(p) < shaft_r_px) ++under_shaft;
            }
            mt.visibility = 1.0 - static_cast<double>(under_shaft) / total;
        }
        // Under a cover: the light that comes through, relative (a marker under 1 mm of blood is hidden).
        if (cover) mt.visibility *= 1.0 - cover_share * (1.0 - scene.cover_transmission);
        // Compose with the background (fluorescence adds), with fresh noise.
        for (int y = 0; y < ww; ++y) {
            const int iy = y0 + y;
            if (iy < 0 || iy >= h) continue;
            for (int x = 0; x < ww; ++x) {
                const int ix = x0 + x;
                if (ix < 0 || ix >= w) continue;
                const float v = window_[static_cast<size_t>(y) * ww + x];
                if (v < 1e-4f) continue;
                const size_t i = static_cast<size_t>(iy) * w + ix;
                const bool under = cover && covered(ix, iy);
                const double through = under ? scene.cover_transmission : 1.0;
                const double bg = under ? scene.cover_background_factor : 1.0;
                const float ref = static_cast<float>((realistic_ ? surface_ref(ix, iy) : background_ref_[i]) *
                                                         transmission * bg +
                                                     amplitude * v * through);
                out[static_cast<size_t>(iy) * stride + ix] = static_cast<Px>(
                    realistic_ ? noisy_at(ref, i, noise_.at(marker_noise, i), static_cast<float>(bg))
                               : noisy(ref, noise_.at(marker_noise, i)));
            }
        }
        truth.markers.push_back(mt);
    }

    // The shaft is opaque and in front of everything.
    if (shaft) {
        const uint64_t shaft_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 4);
        for (int y = 0; y < h; ++y) {
            // Distance is linear in x along a row: find the covered interval.
            const Eigen::Vector2d d = (sb - sa).normalized();
            if (std::abs(d.y()) < 1e-9) {
                if (std::abs(y - sa.y()) >= shaft_r_px) continue;
                for (int x = 0; x < w; ++x) {
                    out[static_cast<size_t>(y) * stride + x] =
                        static_cast<Px>(pixel_dn(kShaftRefDn, static_cast<size_t>(y) * w + x,
                                                 noise_.at(shaft_noise, static_cast<size_t>(y) * w + x)));
                }
                continue;
            }
            // signed distance s(x) = d.x*(y - sa.y) - d.y*(x - sa.x); |s| < r
            const double c = d.x() * (y - sa.y()) + d.y() * sa.x();
            double xa = (c - shaft_r_px) / d.y(), xb = (c + shaft_r_px) / d.y();
            if (xa > xb) std::swap(xa, xb);
            const int from = std::max(0, static_cast<int>(std::ceil(xa)));
            const int to = std::min(w - 1, static_cast<int>(std::floor(xb)));
            for (int x = from; x <= to; ++x) {
                out[static_cast<size_t>(y) * stride + x] =
                    static_cast<Px>(pixel_dn(kShaftRefDn, static_cast<size_t>(y) * w + x,
                                             noise_.at(shaft_noise, static_cast<size_t>(y) * w + x)));
            }
        }
    }

    // Calibration board (in front of the fixture when shown).
    if (scene.board_visible) {
        const Transform board_T_nir = scene.world_T_board.inverse() * rig_.world_T_nir;
        const uint64_t board_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 5);
        // Projected bounding box of the board (11 x 10 squares of 5 mm).
        const double hw = 27.5, hh = 25.0;
        double umin = w, umax = 0, vmin = h, vmax = 0;
        for (double sx : {-1.0, 1.0}) {
            for (double sy : {-1.0, 1.0}) {
                Eigen::Vector2d px;
                if (project(nir_T_world * (scene.world_T_board * Eigen::Vector3d(sx * hw, sy * hh, 0)), px)) {
                    umin = std::min(umin, px.x());
                    umax = std::max(umax, px.x());
                    vmin = std::min(vmin, px.y());
                    vmax = std::max(vmax, px.y());
                }
            }
        }
        const int u0 = std::max(0, static_cast<int>(umin) - 2),
                  u1 = std::min(w - 1, static_cast<int>(umax) + 2);
        const int v0 = std::max(0, static_cast<int>(vmin) - 2),
                  v1 = std::min(h - 1, static_cast<int>(vmax) + 2);
        const Eigen::Vector3d origin = board_T_nir.translation();
        // Rays of the 3 x 3 sub-samples from the per-pixel undistortion map
        // (bilinear between pixel centres; the distortion is smooth), not
        // from an iterative undistortion per sample.
        if (ray_map_.empty()) {
            ray_map_.resize(static_cast<size_t>(w) * h * 2);
            for (int y = 0; y < h; ++y) {
                for (int x = 0; x < w; ++x) {
                    Eigen::Vector2d xn;
                    if (realistic_) {
                        xn = lens_.normalised(Eigen::Vector2d(x, y));
                    } else {
                        const Eigen::Vector3d r = rig_.nir.ray(Eigen::Vector2d(x, y));
                        xn = {r.x() / r.z(), r.y() / r.z()};
                    }
                    ray_map_[(static_cast<size_t>(y) * w + x) * 2] = static_cast<float>(xn.x());
                    ray_map_[(static_cast<size_t>(y) * w + x) * 2 + 1] = static_cast<float>(xn.y());
                }
            }
        }
        auto ray_at = [&](double px, double py) {
            const double fx = std::clamp(px, 0.0, w - 1.001), fy = std::clamp(py, 0.0, h - 1.001);
            const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
            const double ax = fx - ix, ay = fy - iy;
            const float* a = &ray_map_[(static_cast<size_t>(iy) * w + ix) * 2];
            const float* b = a + static_cast<size_t>(w) * 2;
            const double rx = (1 - ay) * ((1 - ax) * a[0] + ax * a[2]) + ay * ((1 - ax) * b[0] + ax * b[2]);
            const double ry = (1 - ay) * ((1 - ax) * a[1] + ax * a[3]) + ay * ((1 - ax) * b[1] + ax * b[3]);
            return Eigen::Vector3d(rx, ry, 1.0);
        };
        // Reflectance of the board at a sub-pixel position (-1: off the board).
        auto board_at = [&](double px, double py) {
            const Eigen::Vector3d dir = board_T_nir.linear() * ray_at(px, py);
            if (std::abs(dir.z()) < 1e-9) return -1.0;
            const double t = -origin.z() / dir.z();
            if (t <= 0) return -1.0;
            const Eigen::Vector3d p = origin + t * dir;
            if (std::abs(p.x()) > hw || std::abs(p.y()) > hh) return -1.0;
            const int cx = static_cast<int>(std::floor((p.x() + hw) / 5.0));
            const int cy = static_cast<int>(std::floor((p.y() + hh) / 5.0));
            return ((cx + cy) & 1) ? 0.08 : 0.9;
        };
        // Pixel area integral: one sample where the pixel's four corners see
        // the same square, 8 x 8 samples where an edge crosses it (corners
        // then stay within ~0.03 px of their true position; 3 x 3 samples
        // quantised edges to 1/3 px, which biased the calibration's
        // principal point by up to 2 px).
        constexpr int kN = 8;
        for (int y = v0; y <= v1; ++y) {
            for (int x = u0; x <= u1; ++x) {
                double acc = 0;
                int hits = 0;
                const double c00 = board_at(x - 0.5, y - 0.5), c10 = board_at(x + 0.5, y - 0.5);
                const double c01 = board_at(x - 0.5, y + 0.5), c11 = board_at(x + 0.5, y + 0.5);
                int total = kN * kN;
                if (c00 >= 0 && c00 == c10 && c00 == c01 && c00 == c11) {
                    acc = c00 * total;
                    hits = total;
                } else {
                    for (int sy = 0; sy < kN; ++sy) {
                        for (int sx = 0; sx < kN; ++sx) {
                            const double r = board_at(x + (sx + 0.5) / kN - 0.5, y + (sy + 0.5) / kN - 0.5);
                            if (r < 0) continue;
                            acc += r;
                            ++hits;
                        }
                    }
                }
                if (hits == 0) continue;
                const size_t i = static_cast<size_t>(y) * w + x;
                const double frac = static_cast<double>(hits) / total;
                const double board_ref = 220.0 * acc / total * (realistic_ ? vignette_[i] : 1.0f);
                const double ref = board_ref + (1.0 - frac) * background_ref_[i];
                out[static_cast<size_t>(y) * stride + x] = static_cast<Px>(
                    realistic_ ? noisy_at(static_cast<float>(ref), i, noise_.at(board_noise, i))
                               : noisy(static_cast<float>(ref), noise_.at(board_noise, i)));
            }
        }
    }

    // Realistic: the lights' flicker (global shutter: one offset per frame)
    // and row noise, dithered to whole DN.
    if (realistic_) {
        const double T = 1e-6 * exposure_us;
        const double flicker_dn = (flicker_factor(scenario_, scene.t_s - 0.5 * T, T) - 1.0) *
                                  scenario_.realism.ambient_dn * signal_scale_ * dn_scale_;
        const uint64_t row_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 6);
        const double row_dn = scenario_.nir_noise ? scenario_.realism.row_noise_e * dn_per_e_ : 0.0;
        for (int y = 0; y < h; ++y) {
            // Uniform in [0, 1): the normal CDF of a table sample.
            const double dither = std::min(
                0.999999, 0.5 * std::erfc(-noise_.at(row_noise, static_cast<uint64_t>(h + y)) * 0.70710678));
            const int offset = static_cast<int>(
                std::floor(flicker_dn + row_dn * noise_.at(row_noise, static_cast<uint64_t>(y)) + dither));
            if (offset == 0) continue;
            Px* row = out + static_cast<size_t>(y) * stride;
            // A pixel at full scale was clipped by the converter after the row's offset: it stays.
            for (int x = 0; x < w; ++x)
                if (row[x] != max_px) row[x] = static_cast<Px>(std::clamp(row[x] + offset, 0, max_px));
        }
    }
    return truth;
}

}  // namespace nirtrack::sim
