#include "nirtrack/depth/depth_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace nirtrack::depth {

Result<geometry::PlenopticGeometry> geometry_from_description(const msg::PlenopticDescription& d) {
    using R = Result<geometry::PlenopticGeometry>;
    geometry::PlenopticGeometry g;
    g.sensor_width_px = static_cast<int>(d.sensor_width_px());
    g.sensor_height_px = static_cast<int>(d.sensor_height_px());
    g.pixel_size_mm = d.pixel_size_mm();
    g.main_lens_focal_mm = d.main_lens_focal_mm();
    g.main_lens_to_mla_mm = d.main_lens_to_mla_mm();
    g.mla_to_sensor_mm = d.mla_to_sensor_mm();
    g.micro_image_pitch_px = d.micro_image_pitch_px();
    g.micro_image_diameter_px = d.micro_image_diameter_px();
    g.mla_rotation_rad = d.mla_rotation_rad();
    g.mla_offset_x_px = d.mla_offset_x_px();
    g.mla_offset_y_px = d.mla_offset_y_px();
    g.mla_columns = static_cast<int>(d.mla_columns());
    g.mla_rows = static_cast<int>(d.mla_rows());
    const std::string who = "plenoptic description of '" + d.camera().to_string() + "': ";
    if (!d.odd_rows_shifted_right()) {
        return R(Status::error(
            who + "odd_rows_shifted_right is false; number the rows so that odd rows are the shifted ones"));
    }
    if (d.lens_types().size() != 3) {
        return R(Status::error(who + std::to_string(d.lens_types().size()) +
                               " lens types (this service handles 3)"));
    }
    for (const auto& t : d.lens_types()) {
        if (t.type_index() > 2)
            return R(Status::error(who + "lens type index " + std::to_string(t.type_index()) + " > 2"));
        g.lens_focal_mm[t.type_index()] = t.focal_length_mm();
    }
    for (double v : {g.pixel_size_mm, g.main_lens_focal_mm, g.main_lens_to_mla_mm, g.mla_to_sensor_mm,
                     g.micro_image_pitch_px, g.micro_image_diameter_px, g.mla_rotation_rad, g.mla_offset_x_px,
                     g.mla_offset_y_px}) {
        if (!std::isfinite(v)) return R(Status::error(who + "NaN or infinite geometry"));
    }
    if (const std::string why = g.validate(); !why.empty()) return R(Status::error(who + why));
    if (d.virtual_width_px() == 0 || d.virtual_height_px() == 0 || !(d.virtual_fx_px() > 0) ||
        !(d.virtual_fy_px() > 0)) {
        return R(Status::error(who + "virtual image grid must have a size and positive focal lengths"));
    }
    const auto& m = d.metric();
    const std::string kind = m.kind().to_string();
    if (kind != "thin_lens" && kind != "rational" && kind != "none") {
        return R(Status::error(who + "metric model kind '" + kind +
                               "' (thin_lens, rational, or none: virtual depth only)"));
    }
    if (kind == "none") return R(std::move(g));
    for (double v : {m.alpha(), m.beta(), m.gamma(), m.valid_z_min_mm(), m.valid_z_max_mm()}) {
        if (!std::isfinite(v)) return R(Status::error(who + "NaN or infinite metric model"));
    }
    if (!(m.valid_z_max_mm() > m.valid_z_min_mm()))
        return R(Status::error(who + "metric model valid range is empty"));
    return R(std::move(g));
}

bool has_metric_model(const msg::PlenopticDescription& d) {
    return d.metric().kind().to_string() != "none";
}

double metric_z(const msg::MetricDepthModel& m, double v) {
    if (m.kind().to_string() == "none") return std::numeric_limits<double>::quiet_NaN();
    const double den = m.gamma() * v + 1.0;
    if (std::abs(den) < 1e-12) return std::numeric_limits<double>::quiet_NaN();
    const double z = (m.alpha() * v + m.beta()) / den;
    const double margin = 0.1 * (m.valid_z_max_mm() - m.valid_z_min_mm());
    if (!(z >= m.valid_z_min_mm() - margin && z <= m.valid_z_max_mm() + margin))
        return std::numeric_limits<double>::quiet_NaN();
    return z;
}

double metric_v(const msg::MetricDepthModel& m, double z) {
    if (m.kind().to_string() == "none") return std::numeric_limits<double>::quiet_NaN();
    // z (gamma v + 1) = alpha v + beta  =>  v = (beta - z) / (gamma z - alpha)
    const double den = m.gamma() * z - m.alpha();
    if (std::abs(den) < 1e-12) return std::numeric_limits<double>::quiet_NaN();
    return (m.beta() - z) / den;
}

std::string search_range_warning(const msg::PlenopticDescription& d, double v_min, double v_max) {
    if (!has_metric_model(d) || !(d.metric().valid_z_max_mm() > d.metric().valid_z_min_mm())) return {};
    const double a = metric_v(d.metric(), d.metric().valid_z_min_mm()),
                 b = metric_v(d.metric(), d.metric().valid_z_max_mm());
    if (!std::isfinite(a) || !std::isfinite(b)) return {};
    const double v_far = std::min(a, b), v_near = std::max(a, b);
    std::string why;
    const auto num = [](double x) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.2f", x);
        return std::string(buf);
    };
    if (v_far < 1.1 * v_min)
        why += "match.v_min " + num(v_min) + " is not 10 % below the far end's virtual depth " + num(v_far);
    if (v_near > v_max / 1.2) {
        why += std::string(why.empty() ? "" : "; ") + "match.v_max " + num(v_max) +
               " is not 20 % above the near end's virtual depth " + num(v_near);
    }
    if (why.empty()) return {};
    return "virtual depth search range too narrow for the description's range z " +
           num(d.metric().valid_z_min_mm()) + ".." + num(d.metric().valid_z_max_mm()) + " mm: " + why +
           " (estimates at that end pile up at the search range's end and are biased)";
}

namespace {
// The description's virtual pinhole grid scaled by `scale`, and the radius of
// a lens's cell on it: the chief rays of the micro-image centres all pass
// through the main lens centre, so on a grid with fx = (D + d) / pixel the
// lenses sit one micro-image pitch apart whatever their depth; each lens
// owns the pixels within 0.75 pitch of it (nearest lens wins).
struct VirtualGrid {
    int w = 1, h = 1;
    double fx = 1, fy = 1, cx = 0, cy = 0, cell = 1;
};

VirtualGrid virtual_grid(const geometry::PlenopticGeometry& g, const msg::PlenopticDescription& d,
                         double scale) {
    VirtualGrid v;
    v.w = std::max(1, static_cast<int>(std::lround(d.virtual_width_px() * scale)));
    v.h = std::max(1, static_cast<int>(std::lround(d.virtual_height_px() * scale)));
    v.fx = d.virtual_fx_px() * scale;
    v.fy = d.virtual_fy_px() * scale;
    v.cx = (d.virtual_cx_px() + 0.5) * scale - 0.5;
    v.cy = (d.virtual_cy_px() + 0.5) * scale - 0.5;
    v.cell = 0.75 * g.micro_image_pitch_px * scale * d.virtual_fx_px() * g.pixel_size_mm /
             (g.main_lens_to_mla_mm + g.mla_to_sensor_mm);
    return v;
}

// Calls fn(pixel index) for the pixels of the cell around (u, v) that are
// nearer to it than to every cell claimed before (`dist`: per pixel, the
// distance to its current owner).
template <class F>
void claim_cell(const VirtualGrid& vg, double u, double v, std::vector<float>& dist, F&& fn) {
    const int x0 = static_cast<int>(std::floor(u - vg.cell)), x1 = static_cast<int>(std::ceil(u + vg.cell));
    const int y0 = static_cast<int>(std::floor(v - vg.cell)), y1 = static_cast<int>(std::ceil(v + vg.cell));
    for (int y = std::max(0, y0); y <= std::min(vg.h - 1, y1); ++y) {
        for (int x = std::max(0, x0); x <= std::min(vg.w - 1, x1); ++x) {
            const float dd = static_cast<float>(std::hypot(x - u, y - v));
            const size_t i = static_cast<size_t>(y) * vg.w + x;
            if (dd > vg.cell || dd >= dist[i]) continue;
            dist[i] = dd;
            fn(i);
        }
    }
}
}  // namespace

void make_products(const MicroLensGrid& grid, const std::vector<LensDepth>& lenses, const RawView& raw,
                   const Vignetting& vig, const msg::PlenopticDescription& d, double scale,
                   DepthProducts& out) {
    const auto& g = grid.geometry();
    const VirtualGrid vg = virtual_grid(g, d, scale);
    const int w = vg.w, h = vg.h;
    const double fx = vg.fx, fy = vg.fy, cx = vg.cx, cy = vg.cy;
    msg::DepthImage& img = out.image;
    img.camera(d.camera());
    img.header().frame_id("plenoptic");
    img.width_px(static_cast<uint32_t>(w));
    img.height_px(static_cast<uint32_t>(h));
    img.fx_px(fx);
    img.fy_px(fy);
    img.cx_px(cx);
    img.cy_px(cy);
    const size_t n = static_cast<size_t>(w) * h;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    img.depth_mm().assign(n, nan);
    img.virtual_depth().assign(n, nan);
    img.confidence().assign(n, 0.0f);
    img.intensity().assign(n, 0);
    std::vector<float> dist(n, std::numeric_limits<float>::max());
    out.points.header().frame_id("plenoptic");
    out.points.floats_per_point(5);
    out.points.data().clear();
    out.valid_lenses = 0;
    const double r_in = 0.5 * g.micro_image_diameter_px * 0.4;
    const bool metric = has_metric_model(d);
    for (size_t k = 0; k < lenses.size(); ++k) {
        const LensDepth& ld = lenses[k];
        if (!std::isfinite(ld.v)) continue;
        const double z = metric_z(d.metric(), ld.v);
        // Without a metric model (kind none): virtual depth only, no point.
        if (!std::isfinite(z) && metric) continue;
        const Lens& L = grid.lenses()[k];
        Eigen::Vector3d o, dir;
        g.pixel_ray(L.image_center_px, L.i, L.j, o, dir);
        if (std::abs(dir.z()) < 1e-9) continue;
        const Eigen::Vector3d p =
            metric ? Eigen::Vector3d(o + dir * ((z - o.z()) / dir.z())) : Eigen::Vector3d(dir / dir.z());
        // Intensity: centre of the micro-image, vignetting removed.
        double sum = 0;
        int cnt = 0;
        for (int y = static_cast<int>(L.image_center_px.y() - r_in);
             y <= static_cast<int>(L.image_center_px.y() + r_in); ++y) {
            for (int x = static_cast<int>(L.image_center_px.x() - r_in);
                 x <= static_cast<int>(L.image_center_px.x() + r_in); ++x) {
                if (x < 0 || y < 0 || x >= raw.width || y >= raw.height) continue;
                sum +=
                    raw.at(x, y) / vig.at(std::hypot(x - L.image_center_px.x(), y - L.image_center_px.y()));
                ++cnt;
            }
        }
        const float intensity = cnt ? static_cast<float>(std::clamp(sum / cnt, 0.0, 255.0)) : 0.0f;
        ++out.valid_lenses;
        if (metric) {
            for (float f : {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                            intensity, ld.confidence}) {
                out.points.data().push_back(f);
            }
        }
        const double u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
        claim_cell(vg, u, v, dist, [&](size_t i) {
            // z of the pixel's own ray at the lens's depth plane (fronto-parallel cell).
            img.depth_mm()[i] = metric ? static_cast<float>(p.z()) : nan;
            img.virtual_depth()[i] = ld.v;
            img.confidence()[i] = ld.confidence;
            img.intensity()[i] = static_cast<uint8_t>(intensity);
        });
    }
    out.points.point_count(static_cast<uint32_t>(out.points.data().size() / 5));
}

void render_total_focus(const MicroLensGrid& grid, const std::vector<LensDepth>& lenses,
                        const PreparedImage& image, const msg::PlenopticDescription& d, double scale,
                        msg::Image& out) {
    const auto& g = grid.geometry();
    const VirtualGrid vg = virtual_grid(g, d, scale);
    const int w = vg.w, h = vg.h;
    const double fx = vg.fx, fy = vg.fy, cx = vg.cx, cy = vg.cy;
    out.header().frame_id("plenoptic");
    out.camera(d.camera());
    out.width_px(static_cast<uint32_t>(w));
    out.height_px(static_cast<uint32_t>(h));
    out.encoding("mono8");
    out.step_bytes(static_cast<uint32_t>(w));
    out.data().assign(static_cast<size_t>(w) * h, 0);
    const auto& all = grid.lenses();
    if (all.empty() || lenses.size() != all.size() || image.data.empty()) return;
    // Median virtual depth of the frame: the fallback plane.
    float v_fallback = median_virtual_depth(lenses);
    if (!std::isfinite(v_fallback)) {
        v_fallback = has_metric_model(d)
                         ? static_cast<float>(0.5 * (g.virtual_depth_of_z(d.metric().valid_z_min_mm()) +
                                                     g.virtual_depth_of_z(d.metric().valid_z_max_mm())))
                         : 3.0f;
    }
    // Owner lens of every pixel: nearest micro-image-centre ray (depth-independent on this grid).
    std::vector<int> owner(static_cast<size_t>(w) * h, -1);
    std::vector<float> dist(owner.size(), std::numeric_limits<float>::max());
    for (size_t k = 0; k < all.size(); ++k) {
        Eigen::Vector3d o, dir;
        g.pixel_ray(all[k].image_center_px, all[k].i, all[k].j, o, dir);
        if (std::abs(dir.z()) < 1e-9) continue;
        claim_cell(vg, fx * dir.x() / dir.z() + cx, fy * dir.y() / dir.z() + cy, dist,
                   [&](size_t i) { owner[i] = static_cast<int>(k); });
    }
    const double r = std::max(1.0, 0.5 * g.micro_image_diameter_px - 1.0);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const size_t i = static_cast<size_t>(y) * w + x;
            const int k = owner[i];
            if (k < 0) continue;
            const float v = std::isfinite(lenses[k].v) ? lenses[k].v : v_fallback;
            const double z = g.z_of_virtual_depth(v);
            if (!(z > 0)) continue;
            const Eigen::Vector3d p((x - cx) / fx * z, (y - cy) / fy * z, z);
            // Micro-images see a point within |b| <= v r of its image: the
            // nearby lenses are sorted by distance, stop beyond that.
            const double reach = (v * r) / g.lens_pitch_px() + 1.0;
            double sum = 0;
            int n = 0;
            const auto look = [&](int idx) {
                const Lens& L = all[static_cast<size_t>(idx)];
                Eigen::Vector2d s;
                if (!g.project_through_lens(p, L.i, L.j, s)) return;
                if ((s - L.image_center_px).squaredNorm() > r * r) return;
                const float val = image.bilinear(s.x(), s.y());
                if (val < 0) return;
                sum += val;
                ++n;
            };
            look(k);
            for (const LensNeighbour& nb : all[static_cast<size_t>(k)].nearby) {
                if (nb.distance_pitches > reach) break;
                look(nb.index);
            }
            if (n > 0) out.data()[i] = static_cast<uint8_t>(std::clamp(sum / n + 0.5, 0.0, 255.0));
        }
    }
}

}  // namespace nirtrack::depth
