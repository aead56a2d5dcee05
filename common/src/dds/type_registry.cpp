#include "nirtrack/dds/type_registry.h"

#include "nirtrack/dds/pubsub_types.h"

namespace nirtrack::dds {

const std::vector<MessageType>& message_types() {
    static const std::vector<MessageType> kTypes = [] {
        std::vector<MessageType> types;
#define NIRTRACK_REGISTER(ns, Name)                                                                     \
    types.push_back(MessageType{                                                                        \
        #ns "::" #Name,                                                                                 \
        [] { return static_cast<eprosima::fastdds::dds::TopicDataType*>(new ns::Name##PubSubType()); }, \
        [](const void* sample, const JsonOptions& options) {                                            \
            return nirtrack::dds::to_json(*static_cast<const ns::Name*>(sample), options);              \
        }});
        NIRTRACK_FOR_EACH_MSG_TYPE(NIRTRACK_REGISTER)
#undef NIRTRACK_REGISTER
        return types;
    }();
    return kTypes;
}

const MessageType* find_message_type(std::string_view name) {
    for (const auto& t : message_types()) {
        if (t.name == name) return &t;
    }
    return nullptr;
}

}  // namespace nirtrack::dds
