#include "nirtrack/dds/generic_reader.h"

#include <fastrtps/rtps/common/SerializedPayload.h>

#include <cstring>
#include <fastdds/dds/topic/TopicDataType.hpp>

namespace nirtrack::dds {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

class RawPubSubType : public fdds::TopicDataType {
public:
    RawPubSubType(const std::string& name, bool keyed) {
        setName(name.c_str());
        m_typeSize = 64 * 1024;  // initial payload size; realloc'd for larger samples
        m_isGetKeyDefined = keyed;
    }
    bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
        const auto* raw = static_cast<RawSample*>(data);
        if (raw->bytes.size() > payload->max_size) return false;
        std::memcpy(payload->data, raw->bytes.data(), raw->bytes.size());
        payload->length = static_cast<uint32_t>(raw->bytes.size());
        return true;
    }
    bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
        auto* raw = static_cast<RawSample*>(data);
        raw->bytes.assign(payload->data, payload->data + payload->length);
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
        const auto* raw = static_cast<RawSample*>(data);
        return [raw] { return static_cast<uint32_t>(raw->bytes.size()); };
    }
    void* createData() override { return new RawSample(); }
    void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
    bool getKey(void*, rtps::InstanceHandle_t* handle, bool) override {
        // Writers send the key hash inline; a raw reader cannot compute it.
        *handle = rtps::InstanceHandle_t();
        return m_isGetKeyDefined;
    }
};

}  // namespace

fdds::TopicDataType* make_raw_type(const std::string& type_name, bool keyed) {
    return new RawPubSubType(type_name, keyed);
}

GenericReader::GenericReader(Participant& participant, std::string topic, Callback callback)
    : ReaderBase(participant, std::move(topic)), callback_(std::move(callback)) {}

GenericReader::~GenericReader() {
    shutdown();
    if (scratch_ != nullptr) type_->deleteData(scratch_);
}

Result<std::unique_ptr<GenericReader>> GenericReader::create(Participant& participant,
                                                             const std::string& topic,
                                                             std::function<fdds::TopicDataType*()> make_type,
                                                             const ExplicitReaderQos& qos,
                                                             Callback callback) {
    using R = Result<std::unique_ptr<GenericReader>>;
    std::unique_ptr<GenericReader> r(
        new GenericReader(participant, dds_topic_name(topic), std::move(callback)));
    r->type_.reset(make_type());
    r->scratch_ = r->type_->createData();
    EndpointOptions options;
    options.explicit_reader_qos = qos;
    Status s = r->init(make_type(), QosClass::kStream, options, true);
    if (!s) return R(s);
    return R(std::move(r));
}

void GenericReader::deliver_all() {
    SampleMeta meta;
    std::lock_guard<std::mutex> lock(take_mutex_);
    while (take_raw(scratch_, &meta)) {
        if (callback_) callback_(scratch_, meta);
    }
}

}  // namespace nirtrack::dds
