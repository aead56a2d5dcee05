#include "nirtrack/common/clock.h"

#include <cstdio>
#include <ctime>

namespace nirtrack {

namespace {
int64_t read_clock(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

int64_t realtime_ns() {
    return read_clock(CLOCK_REALTIME);
}
int64_t monotonic_ns() {
    return read_clock(CLOCK_MONOTONIC);
}

std::string format_utc(int64_t stamp_ns) {
    const time_t seconds = static_cast<time_t>(stamp_ns / 1'000'000'000);
    const int millis = static_cast<int>((stamp_ns / 1'000'000) % 1000);
    tm utc{};
    gmtime_r(&seconds, &utc);
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                  utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, millis);
    return buffer;
}

}  // namespace nirtrack
