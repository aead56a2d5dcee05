// Frame time stamps and sequence accounting of a capture, without Aravis.
//
// Time stamps: a camera stamps frames with its own clock. If that clock is the
// host clock (PTP-synchronised GigE cameras), the mapping is the identity.
// Otherwise the offset device -> host is estimated from each frame's arrival:
// a frame cannot arrive before the rest of its exposure after the stamp, its
// payload's transfer over the link and a fixed latency have passed, so
// (arrival - device stamp - that minimum delay) bounds the offset from above,
// and its minimum over a sliding window is the estimate: the frame that
// arrived fastest bounds it best. A clock that drifts by d moves the offset by
// d over the window's length (23 ppm over 100 frames at 20 Hz: 0.1 ms). The
// result is moved to the middle of the exposure according to what the
// camera's stamp marks (start, middle or end of exposure), as
// docs/architecture.md requires of every stamp_ns.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>

namespace nirtrack::capture {

enum class ClockMode { kHostClock, kEstimateOffset, kAuto };
enum class StampReference { kExposureStart, kExposureMiddle, kExposureEnd };

bool parse_clock_mode(const std::string& text, ClockMode& mode);
bool parse_stamp_reference(const std::string& text, StampReference& reference);
// kAuto: a camera whose PtpStatus is Slave stamps by the network's PTP clock, which the host
// follows too (host clock); any other camera (no PTP, or not locked) gets its offset estimated.
ClockMode resolve_clock_mode(ClockMode configured, const std::string& ptp_status);

class FrameClock {
public:
    struct Options {
        ClockMode mode = ClockMode::kHostClock;
        StampReference reference = StampReference::kExposureMiddle;
        int window = 100;                 // frames in the offset estimate
        int64_t transfer_latency_ns = 0;  // fixed delay after the payload's transfer (estimate_offset)
        double link_mbit_s = 0.0;         // the camera's link: the payload's transfer time (0: none)
        int packet_size = 0;              // its GVSP packet size, bytes (0: 1500)
    };
    explicit FrameClock(const Options& options) : options_(options) {}

    // Host-clock stamp of the exposure middle of a frame with device stamp
    // `device_ns` and `payload_bytes` that arrived at host time `arrival_ns`.
    int64_t stamp(int64_t device_ns, int64_t arrival_ns, double exposure_us, size_t payload_bytes = 0);
    // The least time from a frame's device stamp to its arrival.
    int64_t minimum_delay_ns(double exposure_us, size_t payload_bytes) const;
    void set_mode(ClockMode mode) { options_.mode = mode; }
    // The connected camera's link: its rate (0: no transfer counted) and GVSP packet size.
    void set_link(double mbit_s, int packet_size) {
        options_.link_mbit_s = mbit_s;
        options_.packet_size = packet_size;
    }
    ClockMode mode() const { return options_.mode; }
    // Current offset estimate (host - device), ns.
    int64_t offset_ns() const { return offset_ns_; }
    void reset();

private:
    Options options_;
    static constexpr int kSettleFrames = 3;  // frames in flight when the exposure changes
    std::deque<int64_t> window_;
    int64_t offset_ns_ = 0;
    double last_exposure_us_ = -1.0;
    int settle_frames_ = 0;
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
