#include "nirtrack/record/player.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace nirtrack::record {

Status Player::open(const std::string& path) {
    auto src = open_file_source(path);
    if (!src) return src.status();
    source_ = std::move(src.value());
    auto summary = read_summary(*source_);
    if (summary) {
        summary_ = std::move(summary.value());
        indexed_ = true;
        first_log_time_ = summary_.statistics ? summary_.statistics->message_start_time : 0;
        if (!summary_.statistics) {
            for (const auto& c : summary_.chunks)
                first_log_time_ =
                    first_log_time_ ? std::min(first_log_time_, c.message_start_time) : c.message_start_time;
        }
    } else {
        // Not indexed: learn schemas and channels (and the first time) by reading it through once.
        notes_.push_back(path + ": " + summary.message() + "; replaying what a linear read gives");
        ScanCallbacks cb;
        bool first = true;
        cb.message = [&](const MessageView& m) {
            if (first || m.log_time < first_log_time_) first_log_time_ = m.log_time;
            first = false;
            return true;
        };
        auto scan = scan_mcap(*source_, cb, true);
        if (!scan) return scan.status().with_context(path);
        if (!scan->complete) notes_.push_back(path + ": linear read ends at " + scan->stopped_because);
        summary_.schemas = scan->schemas;
        summary_.channels = scan->channels;
        summary_.profile = scan->profile;
        summary_.library = scan->library;
    }
    decoder_.init(summary_.schemas, summary_.channels);
    for (const auto& n : decoder_.notes()) notes_.push_back(n);
    if (decoder_.topics().empty()) return Status::error(path + ": no replayable nirtrack topic in the file");
    return Status::ok();
}

Result<PlayStats> Player::play(const PlayOptions& o, const Publish& publish, const WaitUntil& wait_until) {
    if (!source_) return Result<PlayStats>::error("play: no file open");
    if (!(o.rate >= 0.0)) return Result<PlayStats>::error("play: rate must be >= 0");
    PlayStats stats;
    std::vector<uint16_t> channels;
    for (const ReplayTopic& t : decoder_.topics()) {
        const bool chosen =
            o.topics.empty() || std::find(o.topics.begin(), o.topics.end(), t.dds_topic) != o.topics.end();
        const bool excluded = std::find(o.exclude_topics.begin(), o.exclude_topics.end(), t.dds_topic) !=
                              o.exclude_topics.end();
        if (chosen && !excluded) channels.insert(channels.end(), t.channels.begin(), t.channels.end());
    }
    for (const std::string& t : o.topics) {
        const bool known = std::any_of(decoder_.topics().begin(), decoder_.topics().end(),
                                       [&](const ReplayTopic& r) { return r.dds_topic == t; });
        if (!known) return Result<PlayStats>::error("topic '" + t + "' is not in the recording");
    }
    if (channels.empty()) return Result<PlayStats>::error("no topic left to replay");
    const auto to_ns = [](double s) { return static_cast<uint64_t>(std::llround(s * 1e9)); };
    const uint64_t start = first_log_time_ + (o.start_s > 0 ? to_ns(o.start_s) : 0);
    const uint64_t end =
        std::isfinite(o.end_s) ? first_log_time_ + to_ns(std::max(0.0, o.end_s)) : UINT64_MAX;

    // A replay that starts after the file's start first gives the state that held there: the last
    // sample before the start of each state topic (a description, a calibration: published once,
    // durable), so that services replayed from the middle of a recording have it as they had live.
    std::vector<std::pair<uint64_t, DecodedSample>> state_at_start;
    if (start > first_log_time_) {
        auto state = state_before(channels, start);
        if (!state) return Result<PlayStats>(state.status());
        state_at_start = std::move(state.value());
    }

    bool stop = false;
    bool have_first = false;
    uint64_t first = 0;
    const MessageCallback on_message = [&](const MessageView& m) {
        if (m.log_time < start || m.log_time > end) return true;
        if (std::find(channels.begin(), channels.end(), m.channel_id) == channels.end()) return true;
        auto decoded = decoder_.decode(m);
        if (!decoded) {
            ++stats.decode_errors;
            stats.last_error = decoded.message();
            return true;
        }
        if (!decoded->has_value()) return true;
        const uint64_t pace = o.pace_by_stamp && m.publish_time != 0 ? m.publish_time : m.log_time;
        const bool first_of_pass = !have_first;
        if (first_of_pass) {
            first = pace;
            have_first = true;
        }
        PlayTime when;
        when.pass = stats.passes;
        when.pass_first = first;
        const int64_t offset = pace > first ? static_cast<int64_t>(pace - first) : 0;
        when.offset_ns = o.rate > 0 ? static_cast<int64_t>(offset / o.rate) : 0;
        if (!wait_until(when)) {
            stop = true;
            return false;
        }
        if (first_of_pass) {
            for (auto& [log_time, sample] : state_at_start) {
                DecodedSample copy = sample;  // the caller may change it; the next pass gives it again
                publish(copy, log_time);
                ++stats.published;
                ++stats.state_at_start;
            }
        }
        publish(**decoded, m.log_time);
        ++stats.published;
        return true;
    };
    do {
        have_first = false;
        ++stats.passes;
        if (Status s = read_range(start, end, channels, on_message); !s) return Result<PlayStats>(s);
    } while (o.loop && !stop && stats.published > 0);
    return stats;
}

Status Player::read_range(uint64_t start, uint64_t end, const std::vector<uint16_t>& channels,
                          const MessageCallback& on_message) {
    if (indexed_) {
        ReadOptions ro;
        ro.start_time = start;
        ro.end_time = end;
        ro.channels = channels;
        return read_messages(*source_, summary_, ro, on_message);
    }
    // No index: every message, in file order; on_message filters by time and channel.
    ScanCallbacks cb;
    cb.message = on_message;
    auto scan = scan_mcap(*source_, cb, true);
    return scan ? Status::ok() : scan.status();
}

Result<std::vector<std::pair<uint64_t, DecodedSample>>> Player::state_before(
    const std::vector<uint16_t>& selected, uint64_t start) {
    std::vector<uint16_t> state_channels;
    for (const ReplayTopic& t : decoder_.topics()) {
        if (t.qos != "state") continue;
        for (const uint16_t c : t.channels)
            if (std::find(selected.begin(), selected.end(), c) != selected.end()) state_channels.push_back(c);
    }
    std::map<std::string, std::pair<uint64_t, DecodedSample>> last;  // by topic
    std::string error;
    const MessageCallback keep = [&](const MessageView& m) {
        if (m.log_time >= start) return true;
        if (std::find(state_channels.begin(), state_channels.end(), m.channel_id) == state_channels.end())
            return true;
        auto decoded = decoder_.decode(m);
        if (!decoded) {
            error = decoded.message();
            return false;
        }
        if (!decoded->has_value()) return true;
        auto& slot = last[(*decoded)->topic->dds_topic];
        if (slot.first <= m.log_time) slot = {m.log_time, std::move(**decoded)};
        return true;
    };
    using State = std::vector<std::pair<uint64_t, DecodedSample>>;
    if (state_channels.empty()) return State{};
    if (Status s = read_range(first_log_time_, start - 1, state_channels, keep); !s) return Result<State>(s);
    if (!error.empty()) return Result<State>::error("the state before the start: " + error);
    State state;
    for (auto& [topic, item] : last) state.push_back(std::move(item));
    std::sort(state.begin(), state.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    return state;
}

}  // namespace nirtrack::record
