#include "nirtrack/sim/texture.h"

#include <cmath>
#include <random>

namespace nirtrack::sim {

Texture::Texture(uint64_t seed, int size, double extent_mm, double feature_mm)
    : size_(size), texels_per_mm_(size / extent_mm), data_(static_cast<size_t>(size) * size, 0.0f) {
    std::mt19937_64 rng(seed * 7919 + 17);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    // Octaves of periodic value noise with smooth interpolation.
    double amplitude = 0.5, total = 0.0;
    for (int octave = 0; octave < 4; ++octave) {
        const int cells = std::max(2, static_cast<int>(std::round(extent_mm / (feature_mm / (1 << octave)))));
        std::vector<float> lattice(static_cast<size_t>(cells) * cells);
        for (float& v : lattice) v = uniform(rng);
        for (int y = 0; y < size; ++y) {
            const double gy = static_cast<double>(y) * cells / size;
            const int y0 = static_cast<int>(gy) % cells, y1 = (y0 + 1) % cells;
            double fy = gy - std::floor(gy);
            fy = fy * fy * (3 - 2 * fy);
            for (int x = 0; x < size; ++x) {
                const double gx = static_cast<double>(x) * cells / size;
                const int x0 = static_cast<int>(gx) % cells, x1 = (x0 + 1) % cells;
                double fx = gx - std::floor(gx);
                fx = fx * fx * (3 - 2 * fx);
                const double a = lattice[y0 * cells + x0] * (1 - fx) + lattice[y0 * cells + x1] * fx;
                const double b = lattice[y1 * cells + x0] * (1 - fx) + lattice[y1 * cells + x1] * fx;
                data_[static_cast<size_t>(y) * size + x] +=
                    static_cast<float>(amplitude * (a * (1 - fy) + b * fy));
            }
        }
        total += amplitude;
        amplitude *= 0.55;
    }
    for (float& v : data_) v = static_cast<float>(v / total);
}

float Texture::sample(double x_mm, double y_mm) const {
    double gx = x_mm * texels_per_mm_ + 0.5 * size_;
    double gy = y_mm * texels_per_mm_ + 0.5 * size_;
    gx -= std::floor(gx / size_) * size_;
    gy -= std::floor(gy / size_) * size_;
    const int x0 = static_cast<int>(gx), y0 = static_cast<int>(gy);
    const int x1 = (x0 + 1) % size_, y1 = (y0 + 1) % size_;
    const float fx = static_cast<float>(gx - x0), fy = static_cast<float>(gy - y0);
    const float* row0 = &data_[static_cast<size_t>(y0 % size_) * size_];
    const float* row1 = &data_[static_cast<size_t>(y1) * size_];
    const float a = row0[x0 % size_] * (1 - fx) + row0[x1] * fx;
    const float b = row1[x0 % size_] * (1 - fx) + row1[x1] * fx;
    return a * (1 - fy) + b * fy;
}

}  // namespace nirtrack::sim
