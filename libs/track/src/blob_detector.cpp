#include "nirtrack/track/blob_detector.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace nirtrack::track {

PixelRect PixelRect::clipped(int width, int height) const {
    return {std::clamp(x0, 0, width), std::clamp(y0, 0, height), std::clamp(x1, 0, width),
            std::clamp(y1, 0, height)};
}

PixelRect PixelRect::around(double u, double v, double half_w, double half_h) {
    return {static_cast<int>(std::floor(u - half_w)), static_cast<int>(std::floor(v - half_h)),
            static_cast<int>(std::ceil(u + half_w)) + 1, static_cast<int>(std::ceil(v + half_h)) + 1};
}

void BlobDetector::begin_frame(const ImageView8& image) {
    image_ = image;
    const size_t n = static_cast<size_t>(image.width) * image.height;
    if (visited_.size() != n) {
        visited_.assign(n, 0);
        generation_ = 0;
    }
    if (++generation_ == 0) {  // wrapped: clear once every 2^32 frames
        std::fill(visited_.begin(), visited_.end(), 0);
        generation_ = 1;
    }
}

void BlobDetector::detect(PixelRect roi, const BlobParams& p, std::vector<Blob>& out, DetectionStats* stats) {
    const int w = image_.width, h = image_.height;
    roi = roi.clipped(w, h);
    if (roi.empty() || !image_.data) return;
    const PixelRect grow = PixelRect{roi.x0 - p.grow_margin_px, roi.y0 - p.grow_margin_px,
                                     roi.x1 + p.grow_margin_px, roi.y1 + p.grow_margin_px}
                               .clipped(w, h);
    const auto in_range = [&](uint8_t g) { return g >= p.gray_min && g <= p.gray_max; };
    for (int y = roi.y0; y < roi.y1; ++y) {
        const uint8_t* row = image_.data + static_cast<size_t>(y) * image_.stride;
        for (int x = roi.x0; x < roi.x1; ++x) {
            if (!in_range(row[x])) continue;
            const int32_t seed = y * w + x;
            if (visited_[seed] == generation_) continue;
            // Flood fill (8-connected) within `grow`.
            pixels_.clear();
            stack_.clear();
            stack_.push_back(seed);
            visited_[seed] = generation_;
            while (!stack_.empty()) {
                const int32_t i = stack_.back();
                stack_.pop_back();
                pixels_.push_back(i);
                const int px = i % w, py = i / w;
                for (int dy = -1; dy <= 1; ++dy) {
                    const int ny = py + dy;
                    if (ny < grow.y0 || ny >= grow.y1) continue;
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int nx = px + dx;
                        if ((dx == 0 && dy == 0) || nx < grow.x0 || nx >= grow.x1) continue;
                        const int32_t j = ny * w + nx;
                        if (visited_[j] == generation_ || !in_range(image_.at(nx, ny))) continue;
                        visited_[j] = generation_;
                        stack_.push_back(j);
                    }
                }
            }
            if (stats) ++stats->components;
            const int area = static_cast<int>(pixels_.size());
            if (area < p.area_min_px || area > p.area_max_px) {
                if (stats) ++stats->rejected_size;
                continue;
            }
            Blob blob;
            if (!measure(p, blob)) {
                if (stats) ++stats->rejected_shape;
                continue;
            }
            if (stats) ++stats->accepted;
            out.push_back(blob);
        }
    }
}

bool BlobDetector::fit_plane(const std::vector<RingPixel>& ring, double plane[3]) {
    double p0 = 0, p1 = 0, p2 = 0;
    double limit = 1e300;  // the first pass takes every pixel
    for (int pass = 0; pass < 2; ++pass) {
        // Normal equations by plain sums (an Eigen outer product per pixel is 3x slower).
        double s1 = 0, s_x = 0, s_y = 0, sxx = 0, sxy = 0, syy = 0, sg = 0, sgx = 0, sgy = 0;
        for (const RingPixel& r : ring) {
            if (r.g - (p0 + p1 * r.dx + p2 * r.dy) > limit) continue;
            const double a = r.a, rx = r.dx, ry = r.dy, g = r.g;
            s1 += a;
            s_x += a * rx;
            s_y += a * ry;
            sxx += a * rx * rx;
            sxy += a * rx * ry;
            syy += a * ry * ry;
            sg += a * g;
            sgx += a * g * rx;
            sgy += a * g * ry;
        }
        Eigen::Matrix3d A;
        A << s1, s_x, s_y, s_x, sxx, sxy, s_y, sxy, syy;
        const Eigen::Vector3d fit = A.ldlt().solve(Eigen::Vector3d(sg, sgx, sgy));
        if (!fit.allFinite()) {
            if (pass == 0) return false;
            break;  // keep the first fit
        }
        p0 = fit(0);
        p1 = fit(1);
        p2 = fit(2);
        if (pass == 1) break;
        double sq = 0, sa = 0;
        for (const RingPixel& r : ring) {
            const double e = r.g - (p0 + p1 * r.dx + p2 * r.dy);
            sq += r.a * e * e;
            sa += r.a;
        }
        limit = 2.0 * std::sqrt(sq / std::max(1e-9, sa));
    }
    plane[0] = p0;
    plane[1] = p1;
    plane[2] = p2;
    return true;
}

namespace {

// Weighted mean and rms (about the mean) of residual(r) over `px`, twice: the
// second time without residuals more than 2 rms from the first mean. False
// if nothing is left.
template <typename Pixels, typename Residual>
bool clipped_mean_rms(const Pixels& px, const Residual& residual, double& mean, double& rms) {
    double limit = 1e300, centre = 0;
    for (int pass = 0; pass < 2; ++pass) {
        double sa = 0, se = 0, sq = 0;
        for (const auto& r : px) {
            const double e = residual(r);
            if (std::abs(e - centre) > limit) continue;
            sa += r.a;
            se += r.a * e;
            sq += r.a * e * e;
        }
        if (sa <= 0) return false;
        mean = se / sa;
        rms = std::sqrt(std::max(0.0, sq / sa - mean * mean));
        centre = mean;
        limit = 2.0 * std::max(rms, 0.5);
    }
    return true;
}

}  // namespace

bool BlobDetector::model_fits(const BlobParams& p, double u, double v, double R,
                              const std::vector<RingPixel>& ring, double ring_u, double ring_v,
                              const double plane[3], float& offset) {
    if (!model_ || model_->width() != image_.width || model_->height() != image_.height) return false;
    const int w = image_.width, h = image_.height;
    const uint32_t max_age = static_cast<uint32_t>(std::max(0, p.background_model_max_age_frames));
    // Every pixel the window can reach as it re-centres (by up to 2 px) seen
    // recently; and how long ago, on average.
    const int x0 = static_cast<int>(std::floor(u - R - 3)), x1 = static_cast<int>(std::ceil(u + R + 3));
    const int y0 = static_cast<int>(std::floor(v - R - 3)), y1 = static_cast<int>(std::ceil(v + R + 3));
    if (x0 < 0 || y0 < 0 || x1 >= w || y1 >= h) return false;
    const double reach2 = (R + 2.5) * (R + 2.5);
    double age_sum = 0;
    int64_t age_count = 0;
    for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
            const double dx = x - u, dy = y - v;
            if (dx * dx + dy * dy > reach2) continue;
            if (!model_->fresh(x, y, max_age)) return false;
            age_sum += model_->age(x, y);
            ++age_count;
        }
    }
    const double window_age = age_sum / static_cast<double>(std::max<int64_t>(1, age_count));
    // The model's residual I - B on the ring, only where it saw the ring at
    // least half as long ago as the window (on a moving marker: the trailing
    // side, seen before the marker came over it): a background that moved
    // with the marker has changed there as under the window, while pixels
    // seen a few frames ago (the leading side) would still agree.
    model_residual_.clear();
    for (const RingPixel& r : ring) {
        const int x = static_cast<int>(std::lround(ring_u + r.dx)),
                  y = static_cast<int>(std::lround(ring_v + r.dy));
        if (x < 0 || y < 0 || x >= w || y >= h || !model_->fresh(x, y, max_age)) continue;
        if (2.0 * model_->age(x, y) < window_age) continue;
        model_residual_.push_back({0.0f, 0.0f, r.g - model_->at(x, y), r.a});
    }
    if (model_residual_.size() < 12) return false;
    double m_mean = 0, m_rms = 0, p_mean = 0, p_rms = 0;
    if (!clipped_mean_rms(
            model_residual_, [](const RingPixel& r) { return static_cast<double>(r.g); }, m_mean, m_rms) ||
        !clipped_mean_rms(
            ring, [&](const RingPixel& r) { return r.g - (plane[0] + plane[1] * r.dx + plane[2] * r.dy); },
            p_mean, p_rms)) {
        return false;
    }
    // A background that moved or changed since the model saw it leaves its
    // texture in I - B, well above the pixel noise and leftover texture the
    // plane's residual holds.
    if (m_rms > p.background_model_max_rms_ratio * std::max(p_rms, 0.5)) return false;
    offset = static_cast<float>(m_mean);
    return true;
}

bool BlobDetector::measure(const BlobParams& p, Blob& blob) {
    const int w = image_.width, h = image_.height;
    PixelRect box{w, h, 0, 0};
    double sx = 0, sy = 0;
    float peak = 0, sum_gray = 0;
    for (int32_t i : pixels_) {
        const int x = i % w, y = i / w;
        box.x0 = std::min(box.x0, x);
        box.y0 = std::min(box.y0, y);
        box.x1 = std::max(box.x1, x + 1);
        box.y1 = std::max(box.y1, y + 1);
        sx += x;
        sy += y;
        const float g = image_.at(x, y);
        peak = std::max(peak, g);
        sum_gray += g;
    }
    const double n = static_cast<double>(pixels_.size());
    // Binary moments for the shape test (+1/12: a pixel's own extent).
    const double mx = sx / n, my = sy / n;
    double m20 = 0, m11 = 0, m02 = 0;
    for (int32_t i : pixels_) {
        const double dx = i % w - mx, dy = i / w - my;
        m20 += dx * dx;
        m11 += dx * dy;
        m02 += dy * dy;
    }
    m20 = m20 / n + 1.0 / 12;
    m02 = m02 / n + 1.0 / 12;
    m11 /= n;
    const double tr = m20 + m02, det = m20 * m02 - m11 * m11;
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = tr / 2 - disc;
    if (l2 <= 0) return false;
    blob.fill = n / (4.0 * M_PI * std::sqrt(l1 * l2));
    blob.axis_ratio = std::sqrt(l1 / l2);
    if (std::abs(blob.fill - 1.0) > p.ellipse_tolerance || blob.axis_ratio > p.max_axis_ratio) return false;

    // Background, a plane b0 + gx dx + gy dy fitted to a ring of pixels
    // around the blob (below gray_min), `gap` pixels out (farther for larger
    // blobs, so blurred tails stay out of it): a gradient of the background
    // texture under the blob would pull the centre; the plane removes it.
    // The ring's median and noise give the weights' floor and the centre's
    // covariance.
    const int margin = p.centroid_margin_px;
    const double r_eq = std::sqrt(n / M_PI);
    const int gap = std::max(margin, static_cast<int>(std::lround(p.ring_gap_factor * r_eq)));
    float background = 0, background_var = 1;
    const auto take_level = [&](const std::vector<RingPixel>& ring) {  // median and variance
        if (ring.empty()) return;
        uint32_t hist[256] = {};
        double sum = 0, sq = 0;
        for (const RingPixel& r : ring) {
            ++hist[static_cast<int>(r.g)];
            sum += r.g;
            sq += static_cast<double>(r.g) * r.g;
        }
        uint32_t acc = 0;
        int median = 0;
        for (; median < 256; ++median) {
            acc += hist[median];
            if (2 * acc >= ring.size()) break;
        }
        background = static_cast<float>(median);
        const double mean = sum / ring.size();
        background_var = static_cast<float>(std::max(1.0, sq / ring.size() - mean * mean));
    };
    Eigen::Vector3d plane(0, 0, 0);
    double plane_u = mx, plane_v = my;  // the plane's origin

    // The circular ring (background_annulus, the default): about the current
    // centre estimate, from the blob's semi-major axis (r_eq sqrt(axis ratio):
    // a marker smeared by motion) plus the gap, ring_px wide, soft one-pixel
    // edges (the weights of fit_plane); refitted as the centre moves, so a
    // blurred blob's tails fall on it evenly and do not tilt it.
    const double ring_in = r_eq * std::sqrt(blob.axis_ratio) + gap, ring_out = ring_in + p.ring_px;
    const auto fit_annulus = [&](double cu, double cv) {
        const double lo2 = (ring_in - 0.5) * (ring_in - 0.5);
        // Inside [in + 0.5, out - 0.5] the weight is 1: no square root.
        const double full_lo2 = (ring_in + 0.5) * (ring_in + 0.5),
                     full_hi2 = (ring_out - 0.5) * (ring_out - 0.5);
        annulus_.clear();
        for_annulus(cu, cv, ring_in - 0.5, ring_out + 0.5, w, h, 1, [&](int x, int y) {
            const double dx = x - cu, dy = y - cv;
            const double d2 = dx * dx + dy * dy;
            const uint8_t g = image_.data[static_cast<size_t>(y) * image_.stride + x];
            if (d2 <= lo2 || g >= p.gray_min) return;
            double a = 1.0;  // > 0 everywhere strictly between lo2 and hi2
            if (d2 < full_lo2 || d2 > full_hi2) {
                const double d = std::sqrt(d2);
                a = std::min({1.0, d - (ring_in - 0.5), (ring_out + 0.5) - d});
            }
            annulus_.push_back({static_cast<float>(dx), static_cast<float>(dy), static_cast<float>(g),
                                static_cast<float>(a)});
        });
        if (annulus_.size() < 12) return false;
        double fit[3];
        if (!fit_plane(annulus_, fit)) return false;
        plane = Eigen::Vector3d(fit[0], fit[1], fit[2]);
        plane_u = cu;
        plane_v = cv;
        return true;
    };
    const bool annulus = p.background_plane && p.background_annulus && fit_annulus(mx, my);
    if (annulus) {
        take_level(annulus_);
    } else {
        // The box ring: a rectangle around the blob's box (background_annulus
        // off, or too little of the circle inside the image), fitted once.
        const PixelRect inner =
            PixelRect{box.x0 - gap, box.y0 - gap, box.x1 + gap, box.y1 + gap}.clipped(w, h);
        const PixelRect ring =
            PixelRect{inner.x0 - p.ring_px, inner.y0 - p.ring_px, inner.x1 + p.ring_px, inner.y1 + p.ring_px}
                .clipped(w, h);
        ring_.clear();
        for (int y = ring.y0; y < ring.y1; ++y) {
            const bool inside_rows = y >= inner.y0 && y < inner.y1;
            for (int x = ring.x0; x < ring.x1; ++x) {
                if (inside_rows && x >= inner.x0 && x < inner.x1) {
                    x = inner.x1 - 1;  // skip the inner box
                    continue;
                }
                const uint8_t g = image_.at(x, y);
                if (g >= p.gray_min) continue;
                ring_.push_back(
                    {static_cast<float>(x - mx), static_cast<float>(y - my), static_cast<float>(g), 1.0f});
            }
        }
        take_level(ring_);
        plane = Eigen::Vector3d(background, 0, 0);
        plane_u = mx;
        plane_v = my;
        if (p.background_plane && ring_.size() >= 12) {
            double fit[3];
            if (fit_plane(ring_, fit)) plane = Eigen::Vector3d(fit[0], fit[1], fit[2]);
        }
    }

    // The background model (blob.background_model), decided after the first
    // centring, where the window's position is known to a pixel: where
    // model_fits, the window is measured against the model (plus one offset);
    // else the plane. Either way sigma_b (the weights' floor, the centre's
    // covariance) is the ring's, so a marker whose frames alternate between
    // the two does not change its floor from frame to frame. The
    // background radius -- the ring's outer edge, or farther where the first
    // centring's second moments say the tails reach farther (a blurring
    // layer) -- is where the model starts learning, so it never learns a tail.
    const double R = r_eq + margin;
    const std::vector<RingPixel>& ring_used = annulus ? annulus_ : ring_;
    double background_radius = annulus ? ring_out : 0.0;
    if (!annulus && p.background_model) {
        for (const RingPixel& r : ring_used)
            background_radius = std::max(background_radius, static_cast<double>(std::hypot(r.dx, r.dy)));
    }
    bool from_model = false;
    float model_offset = 0;
    double model_u = mx, model_v = my;  // where the model's coverage was checked

    // Intensity-weighted centroid in a circular window centred on the
    // current estimate (radius: the blob's equivalent radius plus the
    // margin; soft edge, one pixel wide), iterated: a window centred on the
    // blob truncates it symmetrically, so the centre does not depend on the
    // threshold or on the sub-pixel position, and blurred tails (blood,
    // tissue) are included. Weights I - b.
    const double inner2 = (R - 0.5) * (R - 0.5), outer2 = (R + 0.5) * (R + 0.5);
    const double floor_dn = p.centroid_floor_sigma * std::sqrt(background_var);
    const auto bg_at = [&](int x, int y) {
        if (from_model) return model_->at(x, y) + model_offset + floor_dn;
        return plane(0) + plane(1) * (x - plane_u) + plane(2) * (y - plane_v) + floor_dn;
    };
    // Visits every pixel of the soft window centred at (cu, cv): f(x, y, dx, dy, a, w) with edge
    // weight a and signal weight w = a * max(0, I - b(x, y)).
    const auto for_window = [&](double cu, double cv, const auto& f) {
        const int x0 = std::max(0, static_cast<int>(std::floor(cu - R - 1))),
                  x1 = std::min(w, static_cast<int>(std::ceil(cu + R + 2)));
        const int y0 = std::max(0, static_cast<int>(std::floor(cv - R - 1))),
                  y1 = std::min(h, static_cast<int>(std::ceil(cv + R + 2)));
        for (int y = y0; y < y1; ++y) {
            const uint8_t* row = image_.data + static_cast<size_t>(y) * image_.stride;
            const double dy = y - cv;
            for (int x = x0; x < x1; ++x) {
                const double dx = x - cu;
                const double d2 = dx * dx + dy * dy;
                if (d2 >= outer2) continue;
                const double a = d2 <= inner2 ? 1.0 : R + 0.5 - std::sqrt(d2);
                f(x, y, dx, dy, a, a * std::max(0.0, row[x] - bg_at(x, y)));
            }
        }
    };
    double cu = mx, cv = my, W = 0;
    // Where the window has moved more than 2 px from where the model's
    // coverage was checked, it may reach pixels the model never saw: the plane.
    const auto leave_model_if_moved = [&] {
        if (!from_model || std::hypot(cu - model_u, cv - model_v) <= 2.0) return false;
        from_model = false;
        return true;
    };
    // One re-centring: the window's weighted centroid; false if it holds no signal.
    double wsq = 0;
    const auto recentre = [&] {
        // The circle refitted where the centre moved by more than 0.02 px since
        // its last fit (the last re-centrings move it by less, and a ring 0.02 px
        // off centre tilts by almost nothing); where a refit fails (too little of
        // it in the image), the last fit stays.
        if (annulus && !from_model && std::hypot(cu - plane_u, cv - plane_v) > 0.02) fit_annulus(cu, cv);
        double sw = 0, wsx = 0, wsy = 0;
        wsq = 0;
        for_window(cu, cv, [&](int x, int y, double dx, double dy, double, double wi) {
            sw += wi;
            wsx += wi * x;
            wsy += wi * y;
            wsq += wi * (dx * dx + dy * dy);
        });
        if (sw <= 0) return false;
        cu = wsx / sw;
        cv = wsy / sw;
        W = sw;
        return true;
    };
    for (int iter = 0; iter < p.centroid_iterations; ++iter) {
        leave_model_if_moved();
        if (!recentre()) return false;
        if (iter == 0) {
            // How far the tails reach: extent_factor x the blob's rms radius.
            background_radius =
                std::max(background_radius, p.background_model_extent_factor * std::sqrt(wsq / W));
            if (p.background_model && p.centroid_iterations > 1) {
                model_u = cu;
                model_v = cv;
                const double plane_at[3] = {plane(0), plane(1), plane(2)};
                from_model = ring_used.size() >= 12 &&
                             model_fits(p, cu, cv, R, ring_used, plane_u, plane_v, plane_at, model_offset);
            }
        }
    }
    // The last re-centring too may have taken the window off the checked area:
    // then once more with the plane, so that the moments below see no unseen pixel.
    if (leave_model_if_moved() && !recentre()) return false;
    double s20 = 0, s11 = 0, s02 = 0, c20 = 0, c11 = 0, c02 = 0;
    for_window(cu, cv, [&](int, int, double dx, double dy, double a, double wi) {
        s20 += wi * dx * dx;
        s11 += wi * dx * dy;
        s02 += wi * dy * dy;
        const double var = a * a * (background_var + p.shot_noise_dn * wi);
        c20 += var * dx * dx;
        c11 += var * dx * dy;
        c02 += var * dy * dy;
    });
    const double floor2 = p.centre_sigma_floor_px * p.centre_sigma_floor_px;
    blob.u = cu;
    blob.v = cv;
    blob.spread_xx = s20 / W + 1.0 / 12;
    blob.spread_xy = s11 / W;
    blob.spread_yy = s02 / W + 1.0 / 12;
    blob.cov_xx = c20 / (W * W) + floor2;
    blob.cov_xy = c11 / (W * W);
    blob.cov_yy = c02 / (W * W) + floor2;
    blob.area_px = static_cast<int>(n);
    blob.peak = peak;
    blob.mean = static_cast<float>(sum_gray / n);
    blob.background = background;
    blob.background_sigma = std::sqrt(background_var);
    blob.bbox = box;
    blob.background_radius_px = background_radius;
    blob.background_from_model = from_model;
    return true;
}

}  // namespace nirtrack::track
