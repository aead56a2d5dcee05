// Closed-loop exposure control from marker intensities (what the paper's
// operators did by hand when markers were covered in vivo, seed paper III.C).
//
// Input: the peak intensity of each tracked marker, from tracking/markers.
// The controller keeps the *brightest* tracked marker's peak inside
// [target_min, target_max] DN: below it, exposure grows; above it (or when
// saturating), exposure shrinks, multiplicatively by the ratio to the band's
// middle, limited per step, within [min_exposure, max_exposure]. It acts at
// most every `interval_frames` observations so each change is seen before the next.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace nirtrack::capture {

class AutoExposure {
public:
    struct Options {
        double target_min_dn = 170.0;
        double target_max_dn = 230.0;
        double min_exposure_us = 1000.0;
        double max_exposure_us = 200000.0;
        double max_step = 1.5;    // largest change per step (factor)
        int interval_frames = 4;  // observations between changes
        std::string validate() const;
    };
    explicit AutoExposure(const Options& options) : options_(options) {}

    // One frame's tracked-marker peaks (DN). Returns the new exposure if it
    // should change.
    std::optional<double> update(const std::vector<float>& peaks_dn, double current_exposure_us);

private:
    Options options_;
    int since_change_ = 0;
};

}  // namespace nirtrack::capture
