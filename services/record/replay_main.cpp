// nirtrack-replay: republishes a recording's topics on DDS with their original
// timing, so that services can be re-run on it (docs/recording.md).
#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <thread>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/dds/topics.h"
#include "nirtrack/record/message_codec.h"
#include "nirtrack/record/player.h"

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::record;

namespace {

struct ReplayConfig {
    std::string file;
    double rate = 1.0;
    bool loop = false;
    double start_s = 0.0;
    double end_s = 0.0;
    std::vector<std::string> topics;
    std::vector<std::string> exclude_topics;
    bool restamp = false;
    std::vector<std::string> wait_for_readers;
    double wait_timeout_s = 10.0;
    int start_delay_ms = 500;
    bool pace_by_stamp = false;

    void declare(ConfigSchema& s) {
        s.add("replay.file", &file, "the MCAP recording (also the positional FILE)");
        s.add("replay.rate", &rate, "speed factor: 2 = twice as fast, 0 = as fast as possible", 0.0, 1000.0);
        s.add("replay.loop", &loop, "start again at the end (samples then get new header.seq)");
        s.add("replay.start_s", &start_s, "skip this many seconds from the start of the recording", 0.0, 1e9);
        s.add("replay.end_s", &end_s,
              "stop this many seconds after the start of the recording (0: at its end)", 0.0, 1e9);
        s.add("replay.topics", &topics, "topics to republish (logical names); empty: every recorded topic");
        s.add("replay.exclude_topics", &exclude_topics,
              "topics left out (e.g. tracking/markers, when re-running the tracker)");
        s.add(
            "replay.restamp", &restamp,
            "shift every header.stamp_ns so the recording's first sample is now (default: original stamps)");
        s.add("replay.wait_for_readers", &wait_for_readers,
              "topics that must have a matched reader before the first sample is sent");
        s.add("replay.wait_timeout_s", &wait_timeout_s, "give up waiting for those readers after this long",
              0.0, 3600.0);
        s.add("replay.start_delay_ms", &start_delay_ms, "pause after creating the writers, for discovery", 0,
              60000);
        s.add("replay.pace_by_stamp", &pace_by_stamp,
              "pace by the samples' exposure stamps (publish_time) instead of when they were recorded "
              "(log_time)");
    }
};

ReplayConfig g_config;
std::string g_positional_file;

using Publisher = std::function<bool(AnySample&, int64_t stamp_shift_ns)>;

template <class T>
Result<std::pair<std::unique_ptr<WriterBase>, Publisher>> make_publisher(Participant& p, const ReplayTopic& t,
                                                                         bool assign_seq) {
    QosClass qos = QosClass::kStream;
    if (const TopicInfo* info = find_topic(t.dds_topic))
        qos = info->qos;
    else if (!parse_qos_class(t.qos, qos))
        qos = QosClass::kStream;
    EndpointOptions eo;
    eo.assign_seq = assign_seq;
    auto w = Writer<T>::create(p, t.dds_topic, qos, eo);
    if (!w) return Result<std::pair<std::unique_ptr<WriterBase>, Publisher>>(w.status());
    Writer<T>* raw = w.value().get();
    Publisher pub = [raw](AnySample& any, int64_t shift) {
        T* sample = std::get_if<T>(&any);
        if (!sample) return false;
        if constexpr (requires { sample->header().stamp_ns(); }) {
            if (shift != 0) sample->header().stamp_ns(sample->header().stamp_ns() + shift);
        }
        return raw->write(*sample);
    };
    return std::make_pair(std::unique_ptr<WriterBase>(std::move(w.value())), std::move(pub));
}

int run(ServiceContext& ctx) {
    ReplayConfig c = g_config;
    if (!g_positional_file.empty()) c.file = g_positional_file;
    if (c.file.empty()) {
        log_error("no recording given (nirtrack-replay FILE)");
        return 2;
    }
    Player player;
    Status s = player.open(c.file);
    if (!s) {
        log_error(s.message());
        return 1;
    }
    for (const auto& n : player.notes()) log_warn(n);

    using Factory = std::function<Result<std::pair<std::unique_ptr<WriterBase>, Publisher>>(
        Participant&, const ReplayTopic&, bool)>;
    std::map<std::string, Factory> by_type;
#define NIRTRACK_REPLAY_FACTORY(scope, Name) by_type[#scope "::" #Name] = make_publisher<scope::Name>;
    NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_REPLAY_FACTORY)
#undef NIRTRACK_REPLAY_FACTORY

    PlayOptions po;
    po.rate = c.rate;
    po.loop = c.loop;
    po.start_s = c.start_s;
    if (c.end_s > 0) po.end_s = c.end_s;
    po.topics = c.topics;
    po.exclude_topics = c.exclude_topics;
    po.pace_by_stamp = c.pace_by_stamp;

    std::vector<std::unique_ptr<WriterBase>> writers;
    std::map<std::string, Publisher> publishers;
    std::map<std::string, WriterBase*> writer_by_topic;
    std::string list;
    for (const ReplayTopic& t : player.topics()) {
        const bool chosen = po.topics.empty() ||
                            std::find(po.topics.begin(), po.topics.end(), t.dds_topic) != po.topics.end();
        const bool excluded = std::find(po.exclude_topics.begin(), po.exclude_topics.end(), t.dds_topic) !=
                              po.exclude_topics.end();
        if (!chosen || excluded) continue;
        auto f = by_type.find(t.dds_type);
        if (f == by_type.end()) continue;
        auto made = f->second(ctx.participant, t, c.loop);
        if (!made) {
            log_error(made.message());
            return 1;
        }
        writer_by_topic[t.dds_topic] = made->first.get();
        publishers[t.dds_topic] = std::move(made->second);
        writers.push_back(std::move(made->first));
        list += (list.empty() ? "" : ", ") + t.dds_topic;
    }
    log_info("replaying " + c.file + " (" + list + ") at rate " + std::to_string(c.rate) +
             (c.loop ? ", looped" : ""));
    if (c.start_delay_ms > 0 && wait_for_stop(std::chrono::milliseconds(c.start_delay_ms))) return 0;
    for (const std::string& t : c.wait_for_readers) {
        auto it = writer_by_topic.find(t);
        if (it == writer_by_topic.end()) {
            log_error("replay.wait_for_readers: '" + t + "' is not a replayed topic");
            return 2;
        }
        const int64_t deadline = monotonic_ns() + static_cast<int64_t>(c.wait_timeout_s * 1e9);
        while (it->second->matched_readers() == 0 && monotonic_ns() < deadline && !stop_requested())
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        if (it->second->matched_readers() == 0) {
            log_error("no reader of " + t + " appeared within " + std::to_string(c.wait_timeout_s) + " s");
            return 1;
        }
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);

    int64_t wall0 = monotonic_ns();
    uint64_t pass = 0;
    int64_t stamp_shift = 0;  // restamp: so that each pass's first sample is stamped now
    uint64_t publish_failures = 0;
    auto result = player.play(
        po,
        [&](DecodedSample& d, uint64_t) {
            auto it = publishers.find(d.topic->dds_topic);
            if (it == publishers.end()) return;
            if (!it->second(d.sample, stamp_shift)) ++publish_failures;
            ctx.status.add_count("replay.published");
        },
        [&](const PlayTime& t) {
            if (t.pass != pass) {  // the first sample of a pass: due now
                pass = t.pass;
                wall0 = monotonic_ns() - t.offset_ns;
                if (c.restamp) stamp_shift = realtime_ns() - static_cast<int64_t>(t.pass_first);
            }
            const int64_t wait = wall0 + t.offset_ns - monotonic_ns();
            if (wait > 0) return !wait_for_stop(std::chrono::nanoseconds(wait));
            return !stop_requested();
        });
    if (!result) {
        log_error(result.message());
        return 1;
    }
    for (auto& w : writers) w->wait_for_acknowledgments(std::chrono::milliseconds(2000));
    log_info("published " + std::to_string(result->published) + " samples in " +
             std::to_string(result->passes) + " pass(es) (" + std::to_string(result->state_at_start) +
             " of them the state before the start); " + std::to_string(result->decode_errors) +
             " did not decode" + (result->last_error.empty() ? "" : " (last: " + result->last_error + ")") +
             ", " + std::to_string(publish_failures) + " refused by DDS");
    ctx.status.set_count("replay.decode_errors", result->decode_errors);
    return result->decode_errors == 0 && publish_failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-replay";
    def.summary =
        "The replayer: republishes the nirtrack topics of an MCAP recording (made by nirtrack-record) on "
        "DDS\n"
        "with their original timing, seq numbers and stamps, so that services can be re-run on a recording:\n"
        "  nirtrack-replay FILE [--rate 2] [--loop] [--topics nir/image,...]\n"
        "Samples are decoded with the descriptors stored in the file. See docs/recording.md.";
    def.declare = [](ConfigSchema& s) { g_config.declare(s); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.positional("FILE", &g_positional_file, "the MCAP recording (or replay.file)", false);
        args.alias_for_key("--rate", "replay.rate", &a, "FACTOR", "speed factor (0: as fast as possible)");
        args.alias_for_key("--loop", "replay.loop", &a, "true|false", "start again at the end");
        args.alias_for_key("--start", "replay.start_s", &a, "SECONDS",
                           "skip the first SECONDS (state topics: their last sample before it first)");
        args.alias_for_key("--end", "replay.end_s", &a, "SECONDS", "stop SECONDS after the start");
        args.alias_for_key("--topics", "replay.topics", &a, "[T1,T2]", "topics to replay");
        args.alias_for_key("--exclude", "replay.exclude_topics", &a, "[T1,T2]", "topics to leave out");
    };
    def.run = run;
    return run_service(argc, argv, def);
}
