// Run-time table of every message type, for tools that pick the type of a
// topic at run time (`nirtrack echo`, the recorder): make its TopicDataType,
// create/destroy a sample, and turn a sample into JSON.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "nirtrack/dds/message_json.h"

namespace eprosima::fastdds::dds {
class TopicDataType;
}

namespace nirtrack::dds {

struct MessageType {
    std::string name;  // DDS type name, "nirtrack::msg::Image"
    std::function<eprosima::fastdds::dds::TopicDataType*()> make_type_support;
    std::function<Json(const void* sample, const JsonOptions& options)> to_json;
};

const std::vector<MessageType>& message_types();
const MessageType* find_message_type(std::string_view name);

}  // namespace nirtrack::dds
