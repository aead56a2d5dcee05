// Synthetic NIR frames for the tracking tests: dome-profile markers
// (bg + amp sqrt(1 - (r/R)^2), pixel-integrated), optional noise.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "nirtrack/track/blob_detector.h"

namespace nirtrack::track::test {

struct TestImage {
    int w = 320, h = 240;
    std::vector<uint8_t> px;
    explicit TestImage(int width = 320, int height = 240, uint8_t bg = 40)
        : w(width), h(height), px(size_t(width) * height, bg) {}
    ImageView8 view() const { return {px.data(), w, h, w}; }
    // The dome profile sqrt(1 - (r/R)^2) integrated over pixel (x, y) with
    // 8 x 8 samples (sx, sy: elongation).
    static double dome_pixel(int x, int y, double cu, double cv, double radius, double sx = 1.0,
                             double sy = 1.0) {
        double acc = 0;
        for (int j = 0; j < 8; ++j) {
            for (int i = 0; i < 8; ++i) {
                const double dx = (x - 0.5 + (i + 0.5) / 8 - cu) / sx,
                             dy = (y - 0.5 + (j + 0.5) / 8 - cv) / sy;
                const double r2 = (dx * dx + dy * dy) / (radius * radius);
                if (r2 < 1) acc += std::sqrt(1 - r2);
            }
        }
        return acc / 64;
    }
    // A dome-profile blob (like a NIRF marker): bg + amp sqrt(1 - (r/R)^2),
    // pixel-integrated, optional elongation.
    void dome(double cu, double cv, double radius, double amp, double sx = 1.0, double sy = 1.0) {
        for (int y = int(cv - radius * sy - 2); y <= int(cv + radius * sy + 2); ++y) {
            for (int x = int(cu - radius * sx - 2); x <= int(cu + radius * sx + 2); ++x) {
                if (x < 0 || y < 0 || x >= w || y >= h) continue;
                const double v = px[size_t(y) * w + x] + amp * dome_pixel(x, y, cu, cv, radius, sx, sy);
                px[size_t(y) * w + x] = uint8_t(std::min(255.0, std::round(v)));
            }
        }
    }
    // The same dome blurred by a Gaussian of `sigma` px (a marker under tissue:
    // scattered light), added to the image.
    void blurred_dome(double cu, double cv, double radius, double amp, double sigma) {
        const int half = int(std::ceil(radius + 4 * sigma + 2));
        const int x0 = int(std::floor(cu)) - half, y0 = int(std::floor(cv)) - half, n = 2 * half + 1;
        std::vector<double> a(size_t(n) * n, 0.0), b(size_t(n) * n, 0.0);
        for (int y = 0; y < n; ++y) {
            for (int x = 0; x < n; ++x) a[size_t(y) * n + x] = dome_pixel(x0 + x, y0 + y, cu, cv, radius);
        }
        const int r = int(std::ceil(4 * sigma));
        std::vector<double> k(size_t(2 * r + 1));
        double sum = 0;
        for (int i = -r; i <= r; ++i) sum += k[size_t(i + r)] = std::exp(-0.5 * i * i / (sigma * sigma));
        for (auto& v : k) v /= sum;
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x)
                for (int i = -r; i <= r; ++i)
                    if (x + i >= 0 && x + i < n)
                        b[size_t(y) * n + x] += k[size_t(i + r)] * a[size_t(y) * n + x + i];
        for (int y = 0; y < n; ++y) {
            for (int x = 0; x < n; ++x) {
                double v = 0;
                for (int i = -r; i <= r; ++i)
                    if (y + i >= 0 && y + i < n) v += k[size_t(i + r)] * b[size_t(y + i) * n + x];
                const int X = x0 + x, Y = y0 + y;
                if (X < 0 || Y < 0 || X >= w || Y >= h) continue;
                px[size_t(Y) * w + X] = uint8_t(std::min(255.0, std::round(px[size_t(Y) * w + X] + amp * v)));
            }
        }
    }
    void noise(double sigma, uint64_t seed) {
        std::mt19937_64 rng(seed);
        std::normal_distribution<double> n(0, sigma);
        for (auto& p : px) p = uint8_t(std::clamp(std::round(p + n(rng)), 0.0, 255.0));
    }
};

}  // namespace nirtrack::track::test
