#include "nirtrack/sim/noise.h"

#include <random>

namespace nirtrack::sim {

namespace {
uint64_t splitmix(uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}
}  // namespace

NoiseTable::NoiseTable(uint64_t seed, int log2_size) : mask_((1ULL << log2_size) - 1) {
    std::mt19937_64 rng(splitmix(seed));
    std::normal_distribution<float> normal(0.0f, 1.0f);
    table_.resize(1ULL << log2_size);
    for (float& v : table_) v = normal(rng);
}

uint64_t NoiseTable::offset_for(uint64_t seed, uint64_t frame, uint64_t stream) {
    return splitmix(splitmix(seed ^ (stream * 0x632be59bd9b4e019ULL)) + frame);
}

}  // namespace nirtrack::sim
