#include "nirtrack/common/log.h"

#include <cstdio>
#include <mutex>

#include "nirtrack/common/clock.h"

namespace nirtrack {

namespace {
std::atomic<LogLevel> g_level{LogLevel::kInfo};
std::mutex g_mutex;
std::string g_tag = "nirtrack";
}  // namespace

bool parse_log_level(std::string_view text, LogLevel& level) {
    static constexpr std::pair<std::string_view, LogLevel> kNames[] = {{"debug", LogLevel::kDebug},
                                                                       {"info", LogLevel::kInfo},
                                                                       {"warn", LogLevel::kWarn},
                                                                       {"error", LogLevel::kError},
                                                                       {"off", LogLevel::kOff}};
    for (const auto& [name, value] : kNames) {
        if (text == name) {
            level = value;
            return true;
        }
    }
    return false;
}

const char* log_level_name(LogLevel level) {
    switch (level) {
        case LogLevel::kDebug:
            return "DEBUG";
        case LogLevel::kInfo:
            return "INFO ";
        case LogLevel::kWarn:
            return "WARN ";
        case LogLevel::kError:
            return "ERROR";
        case LogLevel::kOff:
            return "OFF  ";
    }
    return "?";
}

void set_log_level(LogLevel level) {
    g_level = level;
}
LogLevel log_level() {
    return g_level;
}

void set_log_tag(std::string tag) {
    std::lock_guard<std::mutex> lock(g_mutex);
    g_tag = std::move(tag);
}

void log_message(LogLevel level, std::string_view message) {
    if (level < g_level.load() || level == LogLevel::kOff) return;
    const std::string when = format_utc(realtime_ns());
    std::lock_guard<std::mutex> lock(g_mutex);
    std::fprintf(stderr, "%s %s %s: %.*s\n", when.c_str(), log_level_name(level), g_tag.c_str(),
                 static_cast<int>(message.size()), message.data());
    std::fflush(stderr);
}

void RateLimitedLog::log(LogLevel level, std::string_view message) {
    const int64_t now = monotonic_ns();
    int64_t last = last_ns_.load();
    if (now - last < period_ns_ || !last_ns_.compare_exchange_strong(last, now)) {
        ++suppressed_;
        return;
    }
    const uint64_t suppressed = suppressed_.exchange(0);
    if (suppressed == 0) {
        log_message(level, message);
    } else {
        log_message(level, std::string(message) + " (" + std::to_string(suppressed) +
                               " similar messages suppressed)");
    }
}

}  // namespace nirtrack
