// Test traffic of nirtrack-probe, without DDS: synthetic frames and marker
// arrays whose content can be checked on arrival, and the latency statistics
// the receiver keeps.
//
// Frames: the first 8 bytes hold seq (little endian) and the last row is
// filled with (seq & 0xff), so a receiver detects truncated, stale or mixed-up
// payloads. Markers: `count` markers on circles of 10 mm radius around
// distinct centres, a pure function of the stamp, so the receiver knows the
// expected positions exactly.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"

namespace nirtrack::probe {

// Allocates the frame once (width x height mono8).
void init_test_image(msg::Image& image, uint32_t width_px, uint32_t height_px);
// Marks the frame with `seq` (touches 8 bytes + one row: no full rewrite per frame).
void stamp_test_image(msg::Image& image, uint64_t seq, int64_t stamp_ns);
// Empty string if the frame carries the marks of its header.seq, else why not.
std::string check_test_image(const msg::Image& image);

// Expected position (NIR frame, mm) of marker `id` at `stamp_ns`.
msg::Vector3 expected_marker_position(uint32_t id, int64_t stamp_ns);
void fill_test_markers(msg::MarkerArray& markers, uint32_t count, int64_t stamp_ns);
// Largest distance (mm) of a received marker from its expected position.
double marker_error_mm(const msg::MarkerArray& markers);

// Latency samples in ns; percentiles by sorting at the end.
struct LatencyStats {
    std::vector<int64_t> samples_ns;
    double percentile_ms(double p) const;
    double max_ms() const;
};

}  // namespace nirtrack::probe
