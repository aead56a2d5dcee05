// Deterministic Gaussian noise for the camera models: one table of N(0, 1)
// samples made from the scenario seed, read at per-frame offsets. Rendering a
// frame never calls a random generator per pixel (too slow for 2 Mpx at 20 Hz).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace nirtrack::sim {

class NoiseTable {
public:
    explicit NoiseTable(uint64_t seed, int log2_size = 22);
    // Sample i of the stream that starts at `offset`.
    float at(uint64_t offset, uint64_t i) const { return table_[(offset + i) & mask_]; }
    // `count` consecutive samples starting near `offset` (no wrap-around), for
    // loops that should vectorise. count must not exceed the table size.
    const float* contiguous(uint64_t offset, size_t count) const {
        const uint64_t span = mask_ + 1 - count;
        return table_.data() + (span == 0 ? 0 : offset % span);
    }
    // A well-mixed offset for (frame, stream).
    static uint64_t offset_for(uint64_t seed, uint64_t frame, uint64_t stream);

private:
    std::vector<float> table_;
    uint64_t mask_;
};

}  // namespace nirtrack::sim
