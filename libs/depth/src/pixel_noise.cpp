#include "nirtrack/depth/pixel_noise.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::depth {

PixelNoise estimate_pixel_noise(const RawView& raw, const MicroLensGrid& grid, double radius_fraction) {
    PixelNoise out;
    constexpr int kBin = 8;  // DN per level bin
    constexpr size_t kMinPerBin = 200;
    std::vector<std::vector<std::pair<float, float>>> bins(256 / kBin + 1);  // (squared gradient, m^2)
    std::vector<double> level_sum(bins.size(), 0.0);
    const double r = radius_fraction * 0.5 * grid.geometry().micro_image_diameter_px;
    const double r2 = r * r;
    const auto& all = grid.lenses();
    for (const Lens& l : all) {
        const double cx = l.image_center_px.x(), cy = l.image_center_px.y();
        const int y0 = std::max(1, static_cast<int>(std::ceil(cy - r))),
                  y1 = std::min(raw.height - 2, static_cast<int>(std::floor(cy + r)));
        for (int y = y0; y <= y1; ++y) {
            const double dy = y - cy;
            const double h2 = r2 - dy * dy;
            if (h2 < 0) continue;
            const double h = std::sqrt(h2);
            const int x0 = std::max(1, static_cast<int>(std::ceil(cx - h))),
                      x1 = std::min(raw.width - 2, static_cast<int>(std::floor(cx + h)));
            const uint8_t* a = raw.data + static_cast<size_t>(y - 1) * raw.stride;
            const uint8_t* b = a + raw.stride;
            const uint8_t* c = b + raw.stride;
            for (int x = x0; x <= x1; ++x) {
                const int m = (a[x - 1] - 2 * a[x] + a[x + 1]) - 2 * (b[x - 1] - 2 * b[x] + b[x + 1]) +
                              (c[x - 1] - 2 * c[x] + c[x + 1]);
                const int sum9 =
                    a[x - 1] + a[x] + a[x + 1] + b[x - 1] + b[x] + b[x + 1] + c[x - 1] + c[x] + c[x + 1];
                const int level = sum9 / 9;
                if (level >= 250) continue;  // saturation clips the noise
                // Sobel gradient: uncorrelated with m on white noise (odd
                // against even taps), so, for Gaussian noise, independent of
                // it: selecting by it keeps the noise's distribution.
                const int gx = (a[x + 1] - a[x - 1]) + 2 * (b[x + 1] - b[x - 1]) + (c[x + 1] - c[x - 1]);
                const int gy = (c[x - 1] + 2 * c[x] + c[x + 1]) - (a[x - 1] + 2 * a[x] + a[x + 1]);
                const size_t bin = static_cast<size_t>(level / kBin);
                bins[bin].emplace_back(static_cast<float>(gx * gx + gy * gy), static_cast<float>(m * m));
                level_sum[bin] += sum9 / 9.0;
            }
        }
    }
    double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    std::vector<float> v;
    for (size_t k = 0; k < bins.size(); ++k) {
        std::vector<std::pair<float, float>>& b = bins[k];
        if (b.size() < kMinPerBin) continue;
        // The flattest 30 % (texture adds to m^2, never removes), then the
        // median: variance = median(m^2) / (36 x 0.4549), the median of a
        // chi-square with one degree of freedom being 0.4549 of its mean.
        const size_t keep = std::max<size_t>(kMinPerBin / 2, b.size() * 3 / 10);
        std::nth_element(b.begin(), b.begin() + static_cast<long>(keep - 1), b.end());
        v.clear();
        for (size_t i = 0; i < keep; ++i) v.push_back(b[i].second);
        std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
        const double var = v[v.size() / 2] / (36.0 * 0.4549);
        const double mean_level = level_sum[k] / static_cast<double>(b.size());
        const double w = static_cast<double>(b.size());
        sw += w;
        sx += w * mean_level;
        sy += w * var;
        sxx += w * mean_level * mean_level;
        sxy += w * mean_level * var;
        out.samples += static_cast<long>(b.size());
        ++out.levels;
    }
    if (out.levels < 2) {
        out.why = "fewer than 2 intensity levels with " + std::to_string(kMinPerBin) + " pixels each";
        return out;
    }
    const double den = sw * sxx - sx * sx;
    if (den <= 0) {
        out.why = "one intensity level only";
        return out;
    }
    out.dn_per_e = (sw * sxy - sx * sy) / den;
    out.floor_dn2 = (sy - out.dn_per_e * sx) / sw;
    if (!(out.dn_per_e >= 0) || !std::isfinite(out.floor_dn2)) {
        out.why = "the variance does not grow with the level (slope " + std::to_string(out.dn_per_e) + ")";
        return out;
    }
    out.floor_dn2 = std::max(0.0, out.floor_dn2);
    out.valid = true;
    return out;
}

PixelNoise noise_from_sensor(const msg::SensorNoise& s, double gain, int bytes_per_pixel) {
    PixelNoise out;
    if (!(s.dn_per_e() > 0)) {
        out.why = "the camera description has no sensor noise";
        return out;
    }
    const double k = s.dn_per_e() * (gain > 0 && s.reference_gain() > 0 ? gain / s.reference_gain() : 1.0);
    out.dn_per_e = k;
    out.floor_dn2 = k * s.read_noise_e() * k * s.read_noise_e() + 1.0 / 12.0;
    if (bytes_per_pixel == 2) {
        // mono16 frames are matched on their high byte.
        out.dn_per_e = k / 256.0;
        out.floor_dn2 = out.floor_dn2 / 65536.0 + 1.0 / 12.0;
    }
    out.valid = true;
    return out;
}

PixelNoise noise_from_description(const msg::PlenopticDescription& d, double gain, int bytes_per_pixel) {
    return noise_from_sensor(d.sensor_noise(), gain, bytes_per_pixel);
}

}  // namespace nirtrack::depth
