// Small pixel-format helpers shared by the services that read frames.
#pragma once

#include <cstddef>
#include <cstdint>

namespace nirtrack {

// Mono16 (little endian, 8-bit sensor values in a 16-bit container as the
// capture publishes them: v * 257) to Mono8 by its high byte. `dst` is
// width * height, packed; `src` rows are `src_stride` bytes apart.
inline void mono16_high_byte(const uint8_t* src, int width, int height, size_t src_stride, uint8_t* dst) {
    for (int y = 0; y < height; ++y) {
        const uint8_t* row = src + static_cast<size_t>(y) * src_stride;
        uint8_t* out = dst + static_cast<size_t>(y) * width;
        for (int x = 0; x < width; ++x) out[x] = row[2 * x + 1];
    }
}

}  // namespace nirtrack
