// Clocks. Stamps on topics are host real time (ns since the Unix epoch, see
// docs/architecture.md "Time"); intervals and timeouts use the monotonic clock.
#pragma once

#include <cstdint>
#include <string>

namespace nirtrack {

// Host real-time clock, ns since the Unix epoch (CLOCK_REALTIME).
int64_t realtime_ns();
// Monotonic clock, ns since an arbitrary origin (CLOCK_MONOTONIC).
int64_t monotonic_ns();
// "2026-12-13T14:30:00.123Z" for a realtime stamp.
std::string format_utc(int64_t realtime_ns);

}  // namespace nirtrack
