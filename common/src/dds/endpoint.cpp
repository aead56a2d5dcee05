#include "nirtrack/dds/endpoint.h"

#include <fastdds/dds/core/policy/QosPolicies.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <sstream>
#include <thread>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"

namespace nirtrack::dds {

namespace fdds = eprosima::fastdds::dds;
using RetCode = eprosima::fastrtps::types::ReturnCode_t;

namespace {

const char* policy_name(fdds::QosPolicyId_t id) {
    switch (id) {
        case fdds::RELIABILITY_QOS_POLICY_ID:
            return "RELIABILITY";
        case fdds::DURABILITY_QOS_POLICY_ID:
            return "DURABILITY";
        case fdds::DEADLINE_QOS_POLICY_ID:
            return "DEADLINE";
        case fdds::LIVELINESS_QOS_POLICY_ID:
            return "LIVELINESS";
        case fdds::OWNERSHIP_QOS_POLICY_ID:
            return "OWNERSHIP";
        case fdds::DESTINATIONORDER_QOS_POLICY_ID:
            return "DESTINATION_ORDER";
        case fdds::PRESENTATION_QOS_POLICY_ID:
            return "PRESENTATION";
        case fdds::PARTITION_QOS_POLICY_ID:
            return "PARTITION";
        case fdds::LATENCYBUDGET_QOS_POLICY_ID:
            return "LATENCY_BUDGET";
        case fdds::DATAREPRESENTATION_QOS_POLICY_ID:
            return "DATA_REPRESENTATION";
        default:
            return "other";
    }
}

std::string guid_text(const eprosima::fastrtps::rtps::GUID_t& guid) {
    std::ostringstream os;
    os << guid;
    return os.str();
}

bool wait_matched(const std::atomic<int32_t>& matched, int count, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (matched.load() < count) {
        if (std::chrono::steady_clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

}  // namespace

// ---------------------------------------------------------------- writer

class WriterBase::Listener : public fdds::DataWriterListener {
public:
    explicit Listener(WriterBase& owner) : owner_(owner) {}

    void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
        owner_.stats_.matched = s.current_count;
        log_debug("writer " + owner_.topic_ + ": " + std::to_string(s.current_count) + " reader(s) matched");
    }
    void on_offered_deadline_missed(fdds::DataWriter*, const fdds::OfferedDeadlineMissedStatus& s) override {
        owner_.stats_.deadline_missed += s.total_count_change;
        deadline_log_.log(LogLevel::kWarn, "writer " + owner_.topic_ + ": offered deadline missed (" +
                                               std::to_string(s.total_count) + " in total)");
    }
    void on_offered_incompatible_qos(fdds::DataWriter*,
                                     const fdds::OfferedIncompatibleQosStatus& s) override {
        owner_.stats_.incompatible_qos += s.total_count_change;
        qos_log_.log(LogLevel::kError,
                     "writer " + owner_.topic_ + ": a reader requested incompatible QoS (policy " +
                         policy_name(s.last_policy_id) + "); it will receive nothing from this writer");
    }
    void on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus& s) override {
        owner_.stats_.liveliness_lost += s.total_count_change;
        liveliness_log_.log(LogLevel::kWarn, "writer " + owner_.topic_ + ": liveliness lost");
    }

private:
    WriterBase& owner_;
    RateLimitedLog deadline_log_, qos_log_, liveliness_log_;
};

WriterBase::WriterBase(Participant& participant, std::string topic)
    : Endpoint(std::move(topic), true), participant_(participant) {}

WriterBase::~WriterBase() {
    participant_.unregister_endpoint(this);
    if (writer_ != nullptr) {
        writer_->set_listener(nullptr);
        participant_.publisher()->delete_datawriter(writer_);
    }
}

Status WriterBase::init(fdds::TopicDataType* type, QosClass qos, const EndpointOptions& options) {
    options_ = options;
    Result<fdds::Topic*> topic = participant_.topic(topic_, type);
    if (!topic) return topic.status();
    const std::string profile =
        options.profile_override.empty() ? qos_profile(qos, true) : options.profile_override;
    fdds::DataWriterQos wqos;
    if (participant_.publisher()->get_datawriter_qos_from_profile(profile, wqos) != RetCode::RETCODE_OK) {
        return Status::error("writer " + topic_ + ": QoS profile '" + profile + "' not found in " +
                             participant_.profiles_file());
    }
    if (options.history_depth > 0) {
        wqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
        wqos.history().depth = options.history_depth;
    }
    // The stream class's data-sharing follows the participant (dds.data_sharing), not the profile.
    if (qos == QosClass::kStream) {
        if (participant_.data_sharing())
            wqos.data_sharing().automatic();
        else
            wqos.data_sharing().off();
    }
    listener_ = std::make_unique<Listener>(*this);
    writer_ =
        participant_.publisher()->create_datawriter(*topic, wqos, listener_.get(), fdds::StatusMask::all());
    if (writer_ == nullptr) {
        return Status::error("writer " + topic_ + ": could not create DataWriter with profile '" + profile +
                             "'" +
                             (participant_.security_identity().empty()
                                  ? std::string()
                                  : " (DDS Security: identity '" + participant_.security_identity() +
                                        "' may not publish it? see permissions.xml)"));
    }
    participant_.register_endpoint(this);
    return Status::ok();
}

bool WriterBase::write_raw(void* sample) {
    if (writer_->write(sample)) {
        ++stats_.samples;
        return true;
    }
    ++stats_.write_failures;
    static RateLimitedLog log;
    log.log(LogLevel::kWarn, "writer " + topic_ + ": DDS write failed");
    return false;
}

bool WriterBase::wait_for_readers(int count, std::chrono::milliseconds timeout) const {
    return wait_matched(stats_.matched, count, timeout);
}

bool WriterBase::data_sharing() const {
    return writer_ != nullptr && writer_->get_qos().data_sharing().kind() != fdds::OFF;
}

bool WriterBase::wait_for_acknowledgments(std::chrono::milliseconds timeout) {
    const auto ms = timeout.count();
    eprosima::fastrtps::Duration_t d(static_cast<int32_t>(ms / 1000),
                                     static_cast<uint32_t>((ms % 1000) * 1'000'000));
    return writer_->wait_for_acknowledgments(d) == RetCode::RETCODE_OK;
}

// ---------------------------------------------------------------- reader

class ReaderBase::Listener : public fdds::DataReaderListener {
public:
    explicit Listener(ReaderBase& owner, bool use_callback) : owner_(owner), use_callback_(use_callback) {}

    void on_data_available(fdds::DataReader*) override {
        if (use_callback_) owner_.deliver_all();
    }
    void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
        owner_.stats_.matched = s.current_count;
        log_debug("reader " + owner_.topic_ + ": " + std::to_string(s.current_count) + " writer(s) matched");
    }
    void on_requested_deadline_missed(fdds::DataReader*,
                                      const fdds::RequestedDeadlineMissedStatus& s) override {
        owner_.stats_.deadline_missed += s.total_count_change;
        deadline_log_.log(LogLevel::kWarn, "reader " + owner_.topic_ +
                                               ": requested deadline missed (no sample in time; " +
                                               std::to_string(s.total_count) + " in total)");
    }
    void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
        if (s.not_alive_count_change > 0) {
            owner_.stats_.liveliness_lost += s.not_alive_count_change;
            log_warn("reader " + owner_.topic_ + ": a writer lost liveliness (" +
                     std::to_string(s.alive_count) + " alive, " + std::to_string(s.not_alive_count) +
                     " not alive)");
        } else if (s.alive_count_change > 0) {
            log_debug("reader " + owner_.topic_ + ": writer alive (" + std::to_string(s.alive_count) +
                      " alive)");
        }
    }
    void on_sample_rejected(fdds::DataReader*, const fdds::SampleRejectedStatus& s) override {
        owner_.stats_.rejected += s.total_count_change;
        rejected_log_.log(LogLevel::kWarn, "reader " + owner_.topic_ + ": sample rejected (" +
                                               std::to_string(s.total_count) + " in total)");
    }
    void on_requested_incompatible_qos(fdds::DataReader*,
                                       const fdds::RequestedIncompatibleQosStatus& s) override {
        owner_.stats_.incompatible_qos += s.total_count_change;
        qos_log_.log(LogLevel::kError,
                     "reader " + owner_.topic_ + ": a writer offers incompatible QoS (policy " +
                         policy_name(s.last_policy_id) + "); nothing will be received from it");
    }
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& s) override {
        owner_.stats_.lost += s.total_count_change;
        lost_log_.log(LogLevel::kWarn, "reader " + owner_.topic_ + ": sample lost (" +
                                           std::to_string(s.total_count) + " in total)");
    }

private:
    ReaderBase& owner_;
    bool use_callback_;
    RateLimitedLog deadline_log_, rejected_log_, qos_log_, lost_log_;
};

ReaderBase::ReaderBase(Participant& participant, std::string topic)
    : Endpoint(std::move(topic), false), participant_(participant) {}

ReaderBase::~ReaderBase() {
    shutdown();
}

void ReaderBase::shutdown() {
    participant_.unregister_endpoint(this);
    if (reader_ != nullptr) {
        reader_->set_listener(nullptr);
        participant_.subscriber()->delete_datareader(reader_);
        reader_ = nullptr;
    }
}

Status ReaderBase::init(fdds::TopicDataType* type, QosClass qos, const EndpointOptions& options,
                        bool use_callback) {
    Result<fdds::Topic*> topic = participant_.topic(topic_, type);
    if (!topic) return topic.status();
    const std::string profile =
        options.profile_override.empty() ? qos_profile(qos, false) : options.profile_override;
    fdds::DataReaderQos rqos;
    if (options.explicit_reader_qos) {
        const ExplicitReaderQos& e = *options.explicit_reader_qos;
        rqos = fdds::DATAREADER_QOS_DEFAULT;
        rqos.reliability().kind =
            e.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
        rqos.durability().kind =
            e.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
        rqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
        rqos.history().depth = e.depth;
        rqos.endpoint().history_memory_policy =
            eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
        rqos.data_sharing().off();
    } else if (participant_.subscriber()->get_datareader_qos_from_profile(profile, rqos) !=
               RetCode::RETCODE_OK) {
        return Status::error("reader " + topic_ + ": QoS profile '" + profile + "' not found in " +
                             participant_.profiles_file());
    }
    if (options.history_depth > 0) {
        rqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
        rqos.history().depth = options.history_depth;
    }
    if (qos == QosClass::kStream && !options.explicit_reader_qos) {
        if (participant_.data_sharing())
            rqos.data_sharing().automatic();
        else
            rqos.data_sharing().off();
    }
    listener_ = std::make_unique<Listener>(*this, use_callback);
    reader_ =
        participant_.subscriber()->create_datareader(*topic, rqos, listener_.get(), fdds::StatusMask::all());
    if (reader_ == nullptr) {
        return Status::error("reader " + topic_ + ": could not create DataReader with profile '" + profile +
                             "'" +
                             (participant_.security_identity().empty()
                                  ? std::string()
                                  : " (DDS Security: identity '" + participant_.security_identity() +
                                        "' may not subscribe to it? see permissions.xml)"));
    }
    participant_.register_endpoint(this);
    return Status::ok();
}

bool ReaderBase::take_raw(void* sample, SampleMeta* meta) {
    if (reader_ == nullptr) return false;
    fdds::SampleInfo info;
    for (;;) {
        if (reader_->take_next_sample(sample, &info) != RetCode::RETCODE_OK) return false;
        if (info.valid_data) break;  // skip dispose/unregister notifications
    }
    ++stats_.samples;
    if (meta != nullptr) {
        meta->source_timestamp_ns = info.source_timestamp.to_ns();
        meta->reception_ns = realtime_ns();
        meta->writer_guid = guid_text(info.sample_identity.writer_guid());
        meta->valid_data = info.valid_data;
    }
    return true;
}

void ReaderBase::track_seq(const std::string& writer, uint64_t seq) {
    auto it = last_seq_.find(writer);
    if (it != last_seq_.end() && seq > it->second + 1) stats_.lost += seq - it->second - 1;
    last_seq_[writer] = seq;
}

bool ReaderBase::wait(std::chrono::nanoseconds timeout) {
    if (reader_ == nullptr) return false;
    eprosima::fastrtps::Duration_t d(static_cast<int32_t>(timeout.count() / 1'000'000'000),
                                     static_cast<uint32_t>(timeout.count() % 1'000'000'000));
    return reader_->wait_for_unread_message(d);
}

bool ReaderBase::data_sharing() const {
    return reader_ != nullptr && reader_->get_qos().data_sharing().kind() != fdds::OFF;
}

bool ReaderBase::wait_for_writers(int count, std::chrono::milliseconds timeout) const {
    return wait_matched(stats_.matched, count, timeout);
}

}  // namespace nirtrack::dds
