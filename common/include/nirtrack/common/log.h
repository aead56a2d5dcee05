// Process-wide logging to stderr, one line per event:
//   2026-12-13T14:30:00.123Z WARN  capture-nir: frame 812 incomplete (1 of 35 packets missing)
// Thread-safe. Per-frame code must not log unconditionally: use a
// RateLimitedLog, or count and report through ServiceStatus.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>

namespace nirtrack {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kOff = 4 };

// Parses "debug", "info", "warn", "error", "off".
bool parse_log_level(std::string_view text, LogLevel& level);
const char* log_level_name(LogLevel level);

void set_log_level(LogLevel level);
LogLevel log_level();
// Name printed in every line (the service instance).
void set_log_tag(std::string tag);

void log_message(LogLevel level, std::string_view message);
inline void log_debug(std::string_view m) {
    log_message(LogLevel::kDebug, m);
}
inline void log_info(std::string_view m) {
    log_message(LogLevel::kInfo, m);
}
inline void log_warn(std::string_view m) {
    log_message(LogLevel::kWarn, m);
}
inline void log_error(std::string_view m) {
    log_message(LogLevel::kError, m);
}

// Logs at most once per `period_ns`; the next line says how many were
// suppressed in between. Thread-safe.
class RateLimitedLog {
public:
    explicit RateLimitedLog(int64_t period_ns = 1'000'000'000) : period_ns_(period_ns) {}
    void log(LogLevel level, std::string_view message);

private:
    int64_t period_ns_;
    std::atomic<int64_t> last_ns_{INT64_MIN / 2};
    std::atomic<uint64_t> suppressed_{0};
};

}  // namespace nirtrack
