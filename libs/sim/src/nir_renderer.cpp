#include "nirtrack/sim/nir_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace nirtrack::sim {

namespace {
constexpr int kBackgroundFrames = 16;
constexpr double kOpticsSigmaPx = 0.5;
constexpr float kShaftRefDn = 12.0f;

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
    : scenario_(scenario), rig_(rig), noise_(static_cast<uint64_t>(scenario.seed) * 31 + 1) {
    // Static background texture in image space, mean background_dn.
    Texture tex(static_cast<uint64_t>(scenario.seed) + 101, 512, 2048.0, 300.0);
    const int w = rig_.nir.width_px, h = rig_.nir.height_px;
    background_ref_.resize(static_cast<size_t>(w) * h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const float t = tex.sample(x, y);
            background_ref_[static_cast<size_t>(y) * w + x] =
                static_cast<float>(scenario.background_dn * (0.55 + 0.9 * t));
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
    return static_cast<float>(static_cast<int>(std::clamp(dn, 0.0, 255.0) + 0.5));
}

void NirRenderer::prepare_background(double exposure_us, double gain, double transmission) {
    if (exposure_us != cached_exposure_ || gain != cached_gain_ || transmission != cached_transmission_) {
        cached_exposure_ = exposure_us;
        cached_gain_ = gain;
        cached_transmission_ = transmission;
        dn_per_e_ = scenario_.dn_per_e_at_gain_40 * gain / 40.0;
        electrons_per_ref_dn_ = (exposure_us / 50000.0) / scenario_.dn_per_e_at_gain_40;
        signal_scale_ = (exposure_us / 50000.0) * (gain / 40.0);
        const int frames = scenario_.nir_noise ? kBackgroundFrames : 1;
        background_frames_.resize(frames);
        valid_background_frames_ = 0;
    }
    // Re-noise one realisation per call, so a change of exposure or gain (an
    // auto-exposure loop) costs one realisation per frame, not a stall.
    if (valid_background_frames_ < background_frames_.size()) {
        const size_t f = valid_background_frames_;
        const size_t n = background_ref_.size();
        background_frames_[f].resize(n);
        uint8_t* dst = background_frames_[f].data();
        // Same arithmetic as noisy(), in float and branch-free so it vectorises.
        const float e_per_ref = static_cast<float>(electrons_per_ref_dn_ * cached_transmission_);
        const float k = static_cast<float>(dn_per_e_);
        const float read2 = static_cast<float>(scenario_.read_noise_e * scenario_.read_noise_e);
        const float noise_on = scenario_.nir_noise ? 1.0f : 0.0f;
        const float* noise = noise_.contiguous(NoiseTable::offset_for(scenario_.seed, f, 1), n);
        const float* ref = background_ref_.data();
        for (size_t i = 0; i < n; ++i) {
            const float e = ref[i] * e_per_ref;
            float dn = e * k + noise_on * noise[i] * std::sqrt(e + read2) * k;
            dn = std::min(std::max(dn, 0.0f), 255.0f);
            dst[i] = static_cast<uint8_t>(dn + 0.5f);
        }
        ++valid_background_frames_;
    }
}

NirFrameTruth NirRenderer::render(const SceneState& scene, double exposure_us, double gain,
                                  uint64_t frame_index, uint8_t* out, int stride) {
    const int w = rig_.nir.width_px, h = rig_.nir.height_px;
    const double transmission = scene.layer_transmission;
    prepare_background(exposure_us, gain, transmission);
    // Background: each row from one of the pre-noised realisations.
    const uint64_t row_seed = NoiseTable::offset_for(scenario_.seed, frame_index, 2);
    for (int y = 0; y < h; ++y) {
        const size_t f = (row_seed + static_cast<uint64_t>(y) * 0x9e3779b97f4a7c15ULL) >> 60;
        std::memcpy(out + static_cast<size_t>(y) * stride,
                    background_frames_[f % valid_background_frames_].data() + static_cast<size_t>(y) * w, w);
    }
    const Transform nir_T_world = rig_.world_T_nir.inverse();
    const uint64_t marker_noise = NoiseTable::offset_for(scenario_.seed, frame_index, 3);

    // Shaft in the image: a line with a projected radius.
    bool shaft = false;
    Eigen::Vector2d sa, sb;
    double shaft_r_px = 0;
    if (scene.shaft_present) {
        const Eigen::Vector3d p0 = nir_T_world * scene.shaft_point_world;
        const Eigen::Vector3d p1 =
            nir_T_world * (scene.shaft_point_world + scene.shaft_direction_world * 40.0);
        if (rig_.nir.project(p0, sa) && rig_.nir.project(p1, sb) && (sb - sa).norm() > 1e-6) {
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
            if (rig_.nir.project(nir_T_world * p, px)) outline.push_back(px);
        }
    } else if (scene.cover == SceneState::Cover::kHalfPlane) {
        Eigen::Vector2d inside;
        rig_.nir.project(nir_T_world * (scene.cover_point_world - 40.0 * scene.cover_along_world), edge_a);
        rig_.nir.project(nir_T_world * (scene.cover_point_world + 40.0 * scene.cover_along_world), edge_b);
        rig_.nir.project(nir_T_world * (scene.cover_point_world - 10.0 * scene.cover_axis_world), inside);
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
        for (int y = std::max(0, static_cast<int>(vmin)); y <= std::min(h - 1, static_cast<int>(vmax) + 1);
             ++y) {
            for (int x = std::max(0, static_cast<int>(umin));
                 x <= std::min(w - 1, static_cast<int>(umax) + 1); ++x) {
                if (!covered(x, y)) continue;
                uint8_t& px = out[static_cast<size_t>(y) * stride + x];
                px = static_cast<uint8_t>(std::lround(px * f));
            }
        }
    }

    NirFrameTruth truth;
    for (const SceneMarker& m : scene.markers) {
        MarkerTruth mt;
        mt.id = m.id;
        mt.position_nir_mm = nir_T_world * m.position_world_mm;
        mt.in_view = rig_.nir.project(mt.position_nir_mm, mt.pixel) && mt.pixel.x() >= 0 &&
                     mt.pixel.y() >= 0 && mt.pixel.x() <= w - 1 && mt.pixel.y() <= h - 1;
        if (!mt.in_view) {
            mt.visibility = 0;
            truth.markers.push_back(mt);
            continue;
        }
        const double z = mt.position_nir_mm.z();
        const double r_px = rig_.nir.fx_px * scenario_.marker_radius_mm / z;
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
        const double blur_mm = std::hypot(scene.layer_blur_mm, cover_share * scene.cover_blur_mm);
        const double blur_px = rig_.nir.fx_px * blur_mm / z;
        const double sigma = std::sqrt(kOpticsSigmaPx * kOpticsSigmaPx + blur_px * blur_px);
        const int half = static_cast<int>(std::ceil(r_px + 3.0 * sigma + 2.0));
        const int x0 = static_cast<int>(std::floor(mt.pixel.x())) - half;
        const int y0 = static_cast<int>(std::floor(mt.pixel.y())) - half;
        const int ww = 2 * half + 2;
        window_.assign(static_cast<size_t>(ww) * ww, 0.0f);
        // Pixel-integrated dome, 4 x 4 samples per pixel (only where it is).
        const double inv_r2 = 1.0 / (r_px * r_px);
        const int dome_from = std::max(0, half - static_cast<int>(std::ceil(r_px)) - 2);
        const int dome_to = std::min(ww - 1, half + static_cast<int>(std::ceil(r_px)) + 2);
        for (int y = dome_from; y <= dome_to; ++y) {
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
        const double amplitude = scenario_.marker_peak_dn * m.brightness * transmission;
        float peak = 0;
        for (float v : window_) peak = std::max(peak, v);
        mt.peak_dn = std::min(255.0, peak * amplitude * signal_scale_);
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
                const float ref =
                    static_cast<float>(background_ref_[i] * transmission * bg + amplitude * v * through);
                out[static_cast<size_t>(iy) * stride + ix] =
                    static_cast<uint8_t>(noisy(ref, noise_.at(marker_noise, i)));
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
                    out[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(
                        noisy(kShaftRefDn, noise_.at(shaft_noise, static_cast<size_t>(y) * w + x)));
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
                out[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(
                    noisy(kShaftRefDn, noise_.at(shaft_noise, static_cast<size_t>(y) * w + x)));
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
                if (rig_.nir.project(
                        nir_T_world * (scene.world_T_board * Eigen::Vector3d(sx * hw, sy * hh, 0)), px)) {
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
                    const Eigen::Vector3d r = rig_.nir.ray(Eigen::Vector2d(x, y));
                    ray_map_[(static_cast<size_t>(y) * w + x) * 2] = static_cast<float>(r.x() / r.z());
                    ray_map_[(static_cast<size_t>(y) * w + x) * 2 + 1] = static_cast<float>(r.y() / r.z());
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
                const double ref = 220.0 * acc / total + (1.0 - frac) * background_ref_[i];
                out[static_cast<size_t>(y) * stride + x] =
                    static_cast<uint8_t>(noisy(static_cast<float>(ref), noise_.at(board_noise, i)));
            }
        }
    }
    return truth;
}

}  // namespace nirtrack::sim
