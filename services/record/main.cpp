// nirtrack-record: subscribes to nirtrack topics and writes MCAP files with
// protobuf payloads (docs/recording.md). Also `info` and `recover` on files.
#include <sys/resource.h>

#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/common/text_file.h"
#include "nirtrack/common/version.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/dds/topics.h"
#include "nirtrack/record/message_codec.h"
#include "nirtrack/record/record_options.h"
#include "nirtrack/record/record_tools.h"
#include "nirtrack/record/recorder.h"

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::record;

namespace {

RecordConfig g_config;

using Subscribe = std::function<Result<std::unique_ptr<ReaderBase>>(Participant&, const TopicInfo&)>;

struct Wiring {
    SampleEncoder* encoder;
    Recorder* recorder;
    StatusReporter* status;
};

template <class T>
Subscribe subscriber(Wiring w) {
    return [w](Participant& p, const TopicInfo& t) -> Result<std::unique_ptr<ReaderBase>> {
        const std::string topic = t.name;
        const std::string qos = qos_class_name(t.qos);
        const bool latched = t.qos == QosClass::kState;
        auto r = Reader<T>::create(p, topic, t.qos,
                                   [w, topic, qos, latched](const T& sample, const SampleMeta& meta) {
                                       std::vector<RecordItem> items;
                                       w.encoder->encode(topic, qos, latched, sample,
                                                         static_cast<uint64_t>(meta.reception_ns), items);
                                       w.recorder->submit(items);
                                   });
        if (!r) return Result<std::unique_ptr<ReaderBase>>(r.status());
        return std::unique_ptr<ReaderBase>(std::move(r.value()));
    };
}

int run(ServiceContext& ctx) {
    const RecordConfig& c = g_config;
    RecorderOptions ro;
    ro.directory = c.directory;
    ro.file = c.file;
    ro.prefix = c.prefix;
    parse_compression(c.compression, ro.mcap.compression);
    ro.mcap.zstd_level = c.zstd_level;
    ro.mcap.chunk_size = static_cast<uint64_t>(c.chunk_kb) << 10;
    ro.mcap.chunk_max_ns = static_cast<uint64_t>(c.chunk_max_ms) * 1'000'000;
    ro.mcap.sync_chunks = c.sync_chunks;
    ro.mcap.library = "nirtrack-record " NIRTRACK_VERSION;
    ro.split_bytes = static_cast<uint64_t>(c.split_mb) << 20;
    ro.split_ns = static_cast<int64_t>(c.split_s) * 1000000000;
    ro.queue_bytes = static_cast<uint64_t>(c.queue_mb) << 20;
    ro.min_free_bytes = static_cast<uint64_t>(c.min_free_mb) << 20;

    Recorder recorder(ro);
    std::atomic<bool> failed{false};
    recorder.on_error = [&](const std::string& message) {
        failed = true;
        log_error(message);
        ctx.status.report_error(message, msg::SERVICE_ERROR);
    };
    Status s = recorder.start();
    if (!s) {
        log_error(s.message());
        return 1;
    }
    SampleEncoder encoder(EncoderOptions{c.foxglove_views});
    Wiring w{&encoder, &recorder, &ctx.status};
    std::map<std::string, Subscribe> by_type;
#define NIRTRACK_RECORD_SUBSCRIBER(scope, Name) by_type[#scope "::" #Name] = subscriber<scope::Name>(w);
    NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_RECORD_SUBSCRIBER)
#undef NIRTRACK_RECORD_SUBSCRIBER

    std::vector<std::unique_ptr<ReaderBase>> readers;
    std::vector<std::string> names;
    for (const TopicInfo& t : topic_catalog()) {
        const bool chosen =
            c.topics.empty() || std::find(c.topics.begin(), c.topics.end(), t.name) != c.topics.end();
        const bool excluded =
            std::find(c.exclude_topics.begin(), c.exclude_topics.end(), t.name) != c.exclude_topics.end();
        if (!chosen || excluded) continue;
        auto it = by_type.find(t.type_name);
        if (it == by_type.end()) {
            log_error(std::string("no recorder for type ") + t.type_name + " of " + t.name);
            return 1;
        }
        auto r = it->second(ctx.participant, t);
        if (!r) {
            log_error(r.message());
            return 1;
        }
        readers.push_back(std::move(r.value()));
        names.push_back(t.name);
    }
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    log_info("recording " + std::to_string(names.size()) + " topics (" + list + ") to " +
             recorder.stats().current_file + " (" + c.compression + ")");
    ctx.status.set_state(msg::SERVICE_RUNNING);

    const int64_t started_ns = realtime_ns();
    size_t files_seen = 1;
    auto publish_counts = [&](const RecorderStats& st) {
        ctx.status.set_count("record.messages_written", st.messages_written);
        ctx.status.set_count("record.bytes_written", st.bytes_written);
        ctx.status.set_count("record.dropped", st.dropped_queue_full + st.dropped_stopped);
        ctx.status.set_count("record.dropped_queue_full", st.dropped_queue_full);
        ctx.status.set_count("record.files", st.files.size());
        ctx.status.set_count("record.queue_bytes", st.queue_bytes);
        ctx.status.set_count("record.queue_peak_bytes", st.queue_peak_bytes);
        for (const auto& [topic, n] : st.dropped_by_topic) ctx.status.set_count("record.dropped:" + topic, n);
    };
    while (!wait_for_stop(std::chrono::milliseconds(250))) {
        const RecorderStats st = recorder.stats();
        publish_counts(st);
        for (; files_seen < st.files.size(); ++files_seen) log_info("new file: " + st.files[files_seen]);
    }
    // No more samples: the per-topic receive counts are then final and equal
    // what the recorder was given (read before closing, a sample arriving in
    // between was written but not counted).
    for (auto& r : readers) r->close();
    nlohmann::ordered_json topics = nlohmann::ordered_json::object();
    for (size_t i = 0; i < readers.size(); ++i) {
        const EndpointStats& es = readers[i]->stats();
        topics[names[i]] = {
            {"received", es.samples.load()}, {"lost", es.lost.load()}, {"rejected", es.rejected.load()}};
        if (es.samples.load() > 0 || es.lost.load() > 0)
            log_info(names[i] + ": received " + std::to_string(es.samples.load()) + ", lost " +
                     std::to_string(es.lost.load()));
    }
    readers.clear();
    s = recorder.stop();
    const RecorderStats st = recorder.stats();
    publish_counts(st);
    if (!c.stats_file.empty()) {
        struct rusage ru {};
        getrusage(RUSAGE_SELF, &ru);
        const double cpu_s =
            ru.ru_utime.tv_sec + ru.ru_utime.tv_usec / 1e6 + ru.ru_stime.tv_sec + ru.ru_stime.tv_usec / 1e6;
        nlohmann::ordered_json j = {{"messages_written", st.messages_written},
                                    {"bytes_written", st.bytes_written},
                                    {"dropped_queue_full", st.dropped_queue_full},
                                    {"dropped_stopped", st.dropped_stopped},
                                    {"queue_peak_bytes", st.queue_peak_bytes},
                                    {"files", st.files},
                                    {"failed", st.failed},
                                    {"error", st.error},
                                    {"cpu_s", cpu_s},
                                    {"wall_s", (realtime_ns() - started_ns) / 1e9},
                                    {"topics", topics}};
        Status ws = write_text_file(c.stats_file, j.dump(2) + "\n");
        if (!ws) log_error(ws.message());
    }
    log_info("wrote " + std::to_string(st.messages_written) + " messages, " +
             std::to_string(st.bytes_written >> 20) + " MB in " + std::to_string(st.files.size()) +
             " file(s), last " + st.current_file + "; dropped " + std::to_string(st.dropped_queue_full) +
             " (queue full) + " + std::to_string(st.dropped_stopped) + " (stopped)");
    if (!s) {
        log_error(s.message());
        return 1;
    }
    return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-record";
    def.summary =
        "The recorder: subscribes to nirtrack topics (default: all) and writes MCAP files with protobuf "
        "payloads\n"
        "(Foxglove schemas for images, point clouds, poses and transforms; nirtrack.pb.* for the rest), "
        "zstd/lz4\n"
        "chunks, message indexes, a summary and CRCs; rotates by size or time and stops cleanly before the "
        "disk is\n"
        "full. Every completed chunk survives a crash.\n"
        "  nirtrack-record info FILE [--json]          topics, counts, rates, duration, compression\n"
        "  nirtrack-record recover FILE [--out FILE]   a valid indexed file from a truncated one\n"
        "See docs/recording.md.";
    def.declare = [](ConfigSchema& s) { g_config.declare(s); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--out", "record.file", &a, "FILE", "exact path of the (first) file");
        args.alias_for_key("--directory", "record.directory", &a, "DIR",
                           "directory of automatically named files");
        args.alias_for_key("--compression", "record.compression", &a, "KIND", "lz4, zstd, none");
    };
    def.run = run;
    if (argc >= 2 && std::string(argv[1]) == "info") return run_info(argc - 1, argv + 1);
    if (argc >= 2 && std::string(argv[1]) == "recover") return run_recover(argc - 1, argv + 1);
    return run_service(argc, argv, def);
}
