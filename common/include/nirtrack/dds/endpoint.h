// Typed DDS readers and writers.
//
//   auto writer = Writer<msg::Image>::create(participant, "nir/image", QosClass::kStream);
//   writer.value()->write(image);              // assigns header.seq
//
//   auto reader = Reader<msg::MarkerArray>::create(participant, "tracking/markers",
//       QosClass::kTelemetry, [](const msg::MarkerArray& m, const SampleMeta& meta) { ... });
//
// QoS comes from the class's profiles in deploy/dds/profiles.xml. Everything
// DDS reports that means trouble -- incompatible QoS (which otherwise fails
// silently: the endpoints just never match), lost and rejected samples, missed
// deadlines, liveliness changes -- is logged (rate-limited) and counted in
// EndpointStats. Readers also count gaps in header.seq per writer as lost.
//
// Readers work with a callback (called on the DDS listener thread, one sample
// at a time, into a sample object that is reused, so a steady stream does not
// allocate) or by polling with take()/wait().
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "nirtrack/common/log.h"
#include "nirtrack/common/result.h"
#include "nirtrack/dds/participant.h"
#include "nirtrack/dds/pubsub_types.h"
#include "nirtrack/dds/topics.h"

namespace eprosima::fastdds::dds {
class DataWriter;
class DataReader;
}  // namespace eprosima::fastdds::dds

namespace nirtrack::dds {

// QoS given directly instead of by profile; tools use it to build a reader
// that matches whatever writers they discovered.
struct ExplicitReaderQos {
    bool reliable = false;
    bool transient_local = false;
    int depth = 16;
};

// Per-endpoint adjustments on top of the QoS class profile.
struct EndpointOptions {
    int history_depth = 0;                                 // > 0: override the profile's KEEP_LAST depth
    bool assign_seq = true;                                // writers: set header.seq = previous + 1
    std::string profile_override;                          // use this profile name instead of the class's
    std::optional<ExplicitReaderQos> explicit_reader_qos;  // readers: ignore the profile
};

// Information about a received sample.
struct SampleMeta {
    int64_t source_timestamp_ns = 0;  // writer's clock when written
    int64_t reception_ns = 0;         // realtime on arrival (set by the reader)
    std::string writer_guid;
    bool valid_data = true;
};

class WriterBase : public Endpoint {
public:
    ~WriterBase() override;
    int matched_readers() const { return stats_.matched.load(); }
    // Blocks up to `timeout` until at least `count` readers matched.
    bool wait_for_readers(int count, std::chrono::milliseconds timeout) const;
    // Blocks up to `timeout` until every matched reliable reader acknowledged
    // everything written so far (use before leaving, so the last sample lands).
    bool wait_for_acknowledgments(std::chrono::milliseconds timeout);
    // Whether this writer offers Fast DDS data-sharing (ParticipantOptions::data_sharing).
    bool data_sharing() const;

protected:
    WriterBase(Participant& participant, std::string topic);
    Status init(eprosima::fastdds::dds::TopicDataType* type, QosClass qos, const EndpointOptions& options);
    bool write_raw(void* sample);

    Participant& participant_;
    EndpointOptions options_;
    eprosima::fastdds::dds::DataWriter* writer_ = nullptr;

private:
    class Listener;
    std::unique_ptr<Listener> listener_;
};

class ReaderBase : public Endpoint {
public:
    ~ReaderBase() override;
    int matched_writers() const { return stats_.matched.load(); }
    bool wait_for_writers(int count, std::chrono::milliseconds timeout) const;
    // Polling: waits until a sample is unread (true) or the timeout passes.
    bool wait(std::chrono::nanoseconds timeout);
    // Stops receiving: deletes the DataReader, waiting out a running callback.
    // The counters stay readable and final (a recorder reads them after this,
    // so that they equal what it was given). Idempotent; the destructor calls it.
    void close() { shutdown(); }
    // Whether this reader accepts Fast DDS data-sharing (false once closed).
    bool data_sharing() const;

protected:
    ReaderBase(Participant& participant, std::string topic);
    Status init(eprosima::fastdds::dds::TopicDataType* type, QosClass qos, const EndpointOptions& options,
                bool use_callback);
    // Takes one sample into `sample`; updates counters. False if none.
    bool take_raw(void* sample, SampleMeta* meta);
    // Called by the listener thread when data is available (callback mode).
    virtual void deliver_all() = 0;
    // Deletes the DataReader (waiting out a running callback). Derived classes
    // call it in their destructor, before their members go away.
    void shutdown();
    // Counts a gap if `seq` is not the previous seq + 1 of that writer.
    void track_seq(const std::string& writer, uint64_t seq);

    Participant& participant_;
    eprosima::fastdds::dds::DataReader* reader_ = nullptr;
    std::mutex take_mutex_;

private:
    class Listener;
    std::unique_ptr<Listener> listener_;
    std::map<std::string, uint64_t> last_seq_;
};

template <class T>
class Writer : public WriterBase {
public:
    static Result<std::unique_ptr<Writer>> create(Participant& participant, const std::string& topic,
                                                  QosClass qos, const EndpointOptions& options = {}) {
        std::unique_ptr<Writer> w(new Writer(participant, dds_topic_name(topic)));
        Status s = w->init(new typename PubSubTypeOf<T>::type(), qos, options);
        if (!s) return Result<std::unique_ptr<Writer>>(s);
        return Result<std::unique_ptr<Writer>>(std::move(w));
    }

    // Publishes `sample`. If T has a header and assign_seq is on, sets
    // header.seq first. Returns false (and counts it) if DDS refused.
    bool write(T& sample) {
        if constexpr (kHasHeader<T>) {
            if (options_.assign_seq) sample.header().seq(next_seq_++);
        }
        return write_raw(&sample);
    }

private:
    Writer(Participant& participant, std::string topic) : WriterBase(participant, std::move(topic)) {}
    uint64_t next_seq_ = 0;
};

template <class T>
class Reader : public ReaderBase {
public:
    using Callback = std::function<void(const T&, const SampleMeta&)>;

    // With a callback, samples are delivered on the DDS listener thread;
    // without, use take()/wait().
    static Result<std::unique_ptr<Reader>> create(Participant& participant, const std::string& topic,
                                                  QosClass qos, Callback callback = {},
                                                  const EndpointOptions& options = {}) {
        std::unique_ptr<Reader> r(new Reader(participant, dds_topic_name(topic), std::move(callback)));
        Status s = r->init(new typename PubSubTypeOf<T>::type(), qos, options, bool(r->callback_));
        if (!s) return Result<std::unique_ptr<Reader>>(s);
        return Result<std::unique_ptr<Reader>>(std::move(r));
    }

    ~Reader() override { shutdown(); }

    bool take(T& sample, SampleMeta* meta = nullptr) {
        std::lock_guard<std::mutex> lock(take_mutex_);
        SampleMeta local;
        if (!take_raw(&sample, &local)) return false;
        if constexpr (kHasHeader<T>) track_seq(local.writer_guid, sample.header().seq());
        if (meta) *meta = std::move(local);
        return true;
    }

private:
    Reader(Participant& participant, std::string topic, Callback callback)
        : ReaderBase(participant, std::move(topic)), callback_(std::move(callback)) {}

    void deliver_all() override {
        SampleMeta meta;
        while (take(scratch_, &meta)) {
            if (callback_) callback_(scratch_, meta);
        }
    }
    Callback callback_;
    T scratch_;  // reused for every sample: vectors keep their capacity
};

// Readers kept alive together (a workflow's inputs, say). keep() takes the
// result of Reader<T>::create; a failed creation is logged and gives false.
class ReaderSet {
public:
    template <typename R>
    bool keep(R result) {
        if (!result) {
            log_error(result.message());
            return false;
        }
        readers_.push_back(std::move(*result));
        return true;
    }

private:
    std::vector<std::unique_ptr<ReaderBase>> readers_;
};

}  // namespace nirtrack::dds
