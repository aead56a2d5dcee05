#include "nirtrack/capture/auto_exposure.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::capture {

std::string AutoExposure::Options::validate() const {
    if (!(target_min_dn > 0 && target_min_dn < target_max_dn && target_max_dn <= 255)) {
        return "target band must satisfy 0 < min < max <= 255";
    }
    if (!(min_exposure_us > 0 && min_exposure_us < max_exposure_us))
        return "exposure limits must satisfy 0 < min < max";
    if (!(max_step > 1.0)) return "max_step must exceed 1";
    if (interval_frames < 1) return "interval_frames must be >= 1";
    return "";
}

std::optional<double> AutoExposure::update(const std::vector<float>& peaks, double exposure_us) {
    if (peaks.empty()) return std::nullopt;  // nothing tracked: leave the camera alone
    if (++since_change_ < options_.interval_frames) return std::nullopt;
    const double peak = *std::max_element(peaks.begin(), peaks.end());
    if (peak >= options_.target_min_dn && peak <= options_.target_max_dn && peak < 254.5) return std::nullopt;
    const double middle = 0.5 * (options_.target_min_dn + options_.target_max_dn);
    // Saturated peaks hide how bright the marker really is: step down fully.
    double factor = peak >= 254.5 ? 1.0 / options_.max_step : middle / std::max(peak, 1.0);
    factor = std::clamp(factor, 1.0 / options_.max_step, options_.max_step);
    const double next = std::clamp(exposure_us * factor, options_.min_exposure_us, options_.max_exposure_us);
    if (std::abs(next - exposure_us) < 1.0) return std::nullopt;  // at a limit
    since_change_ = 0;
    return next;
}

}  // namespace nirtrack::capture
