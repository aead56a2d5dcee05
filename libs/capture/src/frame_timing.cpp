#include "nirtrack/capture/frame_timing.h"

#include <algorithm>
#include <cmath>

#include "nirtrack/common/gige_link.h"

namespace nirtrack::capture {

bool parse_clock_mode(const std::string& text, ClockMode& mode) {
    if (text == "host_clock")
        mode = ClockMode::kHostClock;
    else if (text == "estimate_offset")
        mode = ClockMode::kEstimateOffset;
    else if (text == "auto")
        mode = ClockMode::kAuto;
    else
        return false;
    return true;
}

bool parse_stamp_reference(const std::string& text, StampReference& reference) {
    if (text == "exposure_start")
        reference = StampReference::kExposureStart;
    else if (text == "exposure_middle")
        reference = StampReference::kExposureMiddle;
    else if (text == "exposure_end")
        reference = StampReference::kExposureEnd;
    else
        return false;
    return true;
}

ClockMode resolve_clock_mode(ClockMode configured, const std::string& ptp_status) {
    if (configured != ClockMode::kAuto) return configured;
    return ptp_status == "Slave" ? ClockMode::kHostClock : ClockMode::kEstimateOffset;
}

int64_t FrameClock::minimum_delay_ns(double exposure_us, size_t payload_bytes) const {
    const int64_t exposure_ns = static_cast<int64_t>(std::llround(exposure_us * 1000.0));
    int64_t rest = 0;  // of the exposure after the stamp's reference
    switch (options_.reference) {
        case StampReference::kExposureStart:
            rest = exposure_ns;
            break;
        case StampReference::kExposureMiddle:
            rest = exposure_ns / 2;
            break;
        case StampReference::kExposureEnd:
            break;
    }
    return rest + gige_transfer_ns(payload_bytes, options_.packet_size, options_.link_mbit_s) +
           options_.transfer_latency_ns;
}

int64_t FrameClock::stamp(int64_t device_ns, int64_t arrival_ns, double exposure_us, size_t payload_bytes) {
    int64_t host = device_ns;
    if (options_.mode == ClockMode::kEstimateOffset) {
        // Frames already exposed when the exposure changed carry the old one: a longer exposure's
        // first frames would make the bound too low, so they do not enter the window.
        if (exposure_us != last_exposure_us_) settle_frames_ = window_.empty() ? 0 : kSettleFrames;
        last_exposure_us_ = exposure_us;
        if (settle_frames_ > 0) {
            --settle_frames_;
        } else {
            window_.push_back(arrival_ns - device_ns - minimum_delay_ns(exposure_us, payload_bytes));
            while (static_cast<int>(window_.size()) > options_.window) window_.pop_front();
            offset_ns_ = *std::min_element(window_.begin(), window_.end());
        }
        host = device_ns + offset_ns_;
    }
    const int64_t half = static_cast<int64_t>(std::llround(exposure_us * 500.0));  // us/2 in ns
    switch (options_.reference) {
        case StampReference::kExposureStart:
            return host + half;
        case StampReference::kExposureMiddle:
            return host;
        case StampReference::kExposureEnd:
            return host - half;
    }
    return host;
}

void FrameClock::reset() {
    window_.clear();
    settle_frames_ = 0;
    last_exposure_us_ = -1.0;
    offset_ns_ = 0;
}

uint64_t FrameIdTracker::observe(uint64_t frame_id) {
    if (frame_id == 0) return 0;
    uint64_t missing = 0;
    if (have_last_ && frame_id > last_ + 1) {
        missing = frame_id - last_ - 1;
    } else if (have_last_ && frame_id < last_ && last_ <= 0xffff && last_ - frame_id > 0x8000) {
        // GigE Vision 1.x block ids are 16 bit and skip 0: 65535 is followed by 1.
        missing = (0xffff - last_) + (frame_id - 1);
    }
    // Otherwise an id going back is a camera restart: a new count starts.
    last_ = frame_id;
    have_last_ = true;
    return missing;
}

}  // namespace nirtrack::capture
