// Readers whose type is chosen at run time, for tools.
//
// GenericReader subscribes with any TopicDataType: one from the type registry
// (decoded samples, for `nirtrack echo`) or RawPubSubType (the serialized
// bytes only, for `nirtrack hz` and bandwidth, which works for any type name,
// ours or not).
#pragma once

#include <cstdint>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nirtrack/dds/endpoint.h"

namespace nirtrack::dds {

// The serialized CDR payload of a sample, encapsulation header included.
struct RawSample {
    std::vector<uint8_t> bytes;
};

// A TopicDataType that only copies bytes. `type_name` must be the writers'
// type name; `keyed` must match theirs (from discovery) or they never match.
eprosima::fastdds::dds::TopicDataType* make_raw_type(const std::string& type_name, bool keyed);

class GenericReader : public ReaderBase {
public:
    // (sample, meta). The sample is a RawSample* for raw types, else the
    // registry type's generated class.
    using Callback = std::function<void(const void*, const SampleMeta&)>;

    static Result<std::unique_ptr<GenericReader>> create(
        Participant& participant, const std::string& topic,
        std::function<eprosima::fastdds::dds::TopicDataType*()> make_type, const ExplicitReaderQos& qos,
        Callback callback);
    ~GenericReader() override;

private:
    GenericReader(Participant& participant, std::string topic, Callback callback);
    void deliver_all() override;

    Callback callback_;
    std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type_;  // allocates scratch_
    void* scratch_ = nullptr;
};

}  // namespace nirtrack::dds
