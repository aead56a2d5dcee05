// Percentiles of a sample, the one definition the project uses for latency
// figures (ServiceStatus, the probe's reports): the value at index
// floor(p * n) of the sorted samples, clamped to the last.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace nirtrack {

// Sorts `samples` in place. p in [0, 1]; `samples` must not be empty.
template <class T>
T percentile_in_place(std::vector<T>& samples, double p) {
    std::sort(samples.begin(), samples.end());
    const size_t i =
        std::min(samples.size() - 1, static_cast<size_t>(p * static_cast<double>(samples.size())));
    return samples[i];
}

}  // namespace nirtrack
