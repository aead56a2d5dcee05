// The replayer's core: reads a recording in log-time order, decodes its
// samples with the file's own descriptors, and hands each to a publish
// callback at its original pace (or faster, slower, looped, a time range, a
// topic selection). No DDS here; the service main publishes.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/record/mcap.h"
#include "nirtrack/record/message_codec.h"

namespace nirtrack::record {

struct PlayOptions {
    double rate = 1.0;  // 2 = twice as fast; 0 = as fast as possible
    bool loop = false;
    double start_s =
        0.0;  // from the first message of the file (state topics: their last sample before it first)
    double end_s = std::numeric_limits<double>::infinity();
    std::vector<std::string> topics;  // logical DDS topics; empty: all
    std::vector<std::string> exclude_topics;
    // Pace by publish_time (the exposure stamps) instead of log_time (when the
    // recorder got each sample): the camera's own cadence, e.g. for a recording
    // of a bench slowed down with clock.speed_factor.
    bool pace_by_stamp = false;
};

// When the next sample is due.
struct PlayTime {
    int64_t offset_ns = 0;    // since the first sample of this pass, already divided by the rate
    uint64_t pass = 0;        // 1, 2, ... (loops)
    uint64_t pass_first = 0;  // the pacing time (log or publish) of the first sample of this pass
};

struct PlayStats {
    uint64_t published = 0;
    uint64_t decode_errors = 0;
    uint64_t passes = 0;
    uint64_t state_at_start = 0;  // of published: state samples from before start_s, given first
    std::string last_error;
};

class Player {
public:
    // Opens the file: its summary, or (a file without one) a linear read, noted in notes().
    Status open(const std::string& path);
    const std::vector<ReplayTopic>& topics() const { return decoder_.topics(); }
    const std::vector<std::string>& notes() const { return notes_; }
    bool indexed() const { return indexed_; }
    uint64_t first_log_time() const { return first_log_time_; }

    // publish(sample, log_time) is called for every sample of the selection (the
    // sample is the caller's to change, e.g. restamp, before it is dropped);
    // wait_until(time) before it says when it is due (offset from the first
    // selected message of the pass, scaled by the rate) and returns false to stop.
    using Publish = std::function<void(DecodedSample&, uint64_t log_time)>;
    using WaitUntil = std::function<bool(const PlayTime&)>;
    Result<PlayStats> play(const PlayOptions& options, const Publish& publish, const WaitUntil& wait_until);

private:
    // Every message of `channels` with a log time in [start, end] to on_message: by the index, or
    // (a file without one) a linear read of all, which on_message must filter itself.
    Status read_range(uint64_t start, uint64_t end, const std::vector<uint16_t>& channels,
                      const MessageCallback& on_message);
    // The last sample before `start` (log time) of each state topic among the `selected` channels,
    // in log-time order.
    Result<std::vector<std::pair<uint64_t, DecodedSample>>> state_before(
        const std::vector<uint16_t>& selected, uint64_t start);

    std::unique_ptr<ByteSource> source_;
    Summary summary_;
    bool indexed_ = false;
    uint64_t first_log_time_ = 0;
    std::vector<std::string> notes_;
    SampleDecoder decoder_;
};

}  // namespace nirtrack::record
