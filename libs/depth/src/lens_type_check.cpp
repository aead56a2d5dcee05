#include "nirtrack/depth/lens_type_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nirtrack::depth {

int LensTypeSharpness::sharpest() const {
    return static_cast<int>(std::max_element(sharpness.begin(), sharpness.end()) - sharpness.begin());
}

LensTypeSharpness lens_type_sharpness(const RawView& raw, const MicroLensGrid& grid, double min_texture_dn,
                                      const std::vector<uint8_t>* only) {
    LensTypeSharpness out;
    std::array<double, 3> sum{0, 0, 0};
    const double r = 0.6 * 0.5 * grid.geometry().micro_image_diameter_px;
    const auto box = [&](int x, int y, int half) {
        double s = 0;
        for (int dy = -half; dy <= half; ++dy) {
            for (int dx = -half; dx <= half; ++dx) s += raw.at(x + dx, y + dy);
        }
        return s / ((2 * half + 1) * (2 * half + 1));
    };
    const auto& lenses = grid.lenses();
    for (size_t k = 0; k < lenses.size(); ++k) {
        if (only && (k >= only->size() || !(*only)[k])) continue;
        const Lens& L = lenses[k];
        const int cx = static_cast<int>(std::lround(L.image_center_px.x())),
                  cy = static_cast<int>(std::lround(L.image_center_px.y()));
        const int ri = static_cast<int>(r);
        if (cx - ri - 3 < 0 || cy - ri - 3 < 0 || cx + ri + 3 >= raw.width || cy + ri + 3 >= raw.height)
            continue;
        double m = 0, q = 0, e = 0;
        int n = 0;
        for (int dy = -ri; dy <= ri; ++dy) {
            for (int dx = -ri; dx <= ri; ++dx) {
                if (dx * dx + dy * dy > r * r) continue;
                const double v = raw.at(cx + dx, cy + dy);
                const double band = box(cx + dx, cy + dy, 1) - box(cx + dx, cy + dy, 3);
                m += v;
                q += v * v;
                e += band * band;
                ++n;
            }
        }
        if (n < 10) continue;
        const double var = q / n - (m / n) * (m / n);
        if (var < min_texture_dn * min_texture_dn) continue;
        const int t = std::clamp(L.type, 0, 2);
        sum[static_cast<size_t>(t)] += std::sqrt(e / n / var);
        ++out.lenses[static_cast<size_t>(t)];
    }
    for (size_t t = 0; t < 3; ++t) out.sharpness[t] = out.lenses[t] ? sum[t] / out.lenses[t] : 0.0;
    return out;
}

std::string check_lens_types(const msg::PlenopticDescription& d, const LensTypeSharpness& s, double median_v,
                             bool* consistent, bool* checked) {
    if (consistent) *consistent = true;
    if (checked) *checked = false;
    char buf[320];
    std::string line = "lens type sharpness:";
    int holder = -1, holders = 0;
    for (const auto& t : d.lens_types()) {
        const unsigned p = t.type_index();
        if (p > 2) continue;
        std::snprintf(buf, sizeof buf, " type %u (v %.3g..%.3g) %.3f over %d;", p, t.virtual_depth_min(),
                      t.virtual_depth_max(), s.sharpness[p], s.lenses[p]);
        line += buf;
        if (median_v >= t.virtual_depth_min() && median_v <= t.virtual_depth_max()) {
            holder = static_cast<int>(p);
            ++holders;
        }
    }
    if (!std::isfinite(median_v) || holders != 1 || s.lenses[static_cast<size_t>(holder)] == 0) {
        return line + " nothing to check (median virtual depth " +
               (std::isfinite(median_v) ? std::to_string(median_v) : "none") +
               " is not in exactly one type's range)";
    }
    if (checked) *checked = true;
    const int sharpest = s.sharpest();
    const bool ok = sharpest == holder || s.sharpness[static_cast<size_t>(sharpest)] <=
                                              1.05 * s.sharpness[static_cast<size_t>(holder)];
    if (consistent) *consistent = ok;
    std::snprintf(
        buf, sizeof buf, " the median virtual depth %.3g lies in type %d's range and type %d is sharpest: %s",
        median_v, holder, sharpest,
        ok ? "consistent"
           : "INCONSISTENT -- the description's lens types are probably mapped onto the wrong lenses");
    return line + buf;
}

std::string check_lens_types(const msg::PlenopticDescription& d, const RawView& raw,
                             const MicroLensGrid& grid, const std::vector<LensDepth>& depth,
                             bool* consistent) {
    return check_lens_types(d, lens_type_sharpness(raw, grid), median_virtual_depth(depth), consistent);
}

}  // namespace nirtrack::depth
