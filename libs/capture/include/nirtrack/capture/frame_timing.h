// Frame time stamps and sequence accounting of a capture, without Aravis.
//
// Time stamps: a camera stamps frames with its own clock. If that clock is the
// host clock (PTP-synchronised GigE cameras, the virtual bench), the mapping
// is the identity. Otherwise the offset device -> host is estimated as the
// minimum over a sliding window of (host arrival - device stamp), minus a
// configured transfer latency: the frame that arrived fastest bounds the
// offset best. The result is moved to the middle of the exposure according to
// what the camera's stamp marks (start, middle or end of exposure), as
// docs/architecture.md requires of every stamp_ns.
#pragma once

#include <cstdint>
#include <deque>
#include <string>

namespace nirtrack::capture {

enum class ClockMode { kHostClock, kEstimateOffset };
enum class StampReference { kExposureStart, kExposureMiddle, kExposureEnd };

bool parse_clock_mode(const std::string& text, ClockMode& mode);
bool parse_stamp_reference(const std::string& text, StampReference& reference);

class FrameClock {
public:
    struct Options {
        ClockMode mode = ClockMode::kHostClock;
        StampReference reference = StampReference::kExposureMiddle;
        int window = 100;                 // frames in the offset estimate
        int64_t transfer_latency_ns = 0;  // known minimum arrival delay (estimate_offset)
    };
    explicit FrameClock(const Options& options) : options_(options) {}

    // Host-clock stamp of the exposure middle of a frame with device stamp
    // `device_ns` that arrived at host time `arrival_ns`.
    int64_t stamp(int64_t device_ns, int64_t arrival_ns, double exposure_us);
    // Current offset estimate (host - device), ns.
    int64_t offset_ns() const { return offset_ns_; }
    void reset();

private:
    Options options_;
    std::deque<int64_t> window_;
    int64_t offset_ns_ = 0;
};

// Counts frames the camera sent but we never got complete, from gaps in the
// frame ids of complete frames (id 0 is "unknown" in GigE Vision and never
// counts; 16-bit GigE Vision 1.x ids wrap from 65535 to 1).
class FrameIdTracker {
public:
    // Returns how many frames are missing before this one.
    uint64_t observe(uint64_t frame_id);
    void reset() { have_last_ = false; }

private:
    bool have_last_ = false;
    uint64_t last_ = 0;
};

}  // namespace nirtrack::capture
