// Procedural textures (value noise, a few octaves) baked into images once, so
// that rendering only does a bilinear lookup. Deterministic from the seed.
#pragma once

#include <cstdint>
#include <vector>

namespace nirtrack::sim {

class Texture {
public:
    // size x size texels covering extent_mm x extent_mm centred on the origin;
    // values in [0, 1] with mean ~0.5.
    Texture(uint64_t seed, int size, double extent_mm, double feature_mm);
    // Bilinear lookup at (x, y) mm; outside the extent the texture repeats.
    float sample(double x_mm, double y_mm) const;

private:
    int size_;
    double texels_per_mm_;
    std::vector<float> data_;
};

}  // namespace nirtrack::sim
