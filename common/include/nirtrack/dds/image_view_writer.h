// Publishing camera frames without copying the pixels into a message first.
//
// ImageViewWriter writes on an `Image` topic (type nirtrack::msg::Image, so
// every reader sees an ordinary Image) from an ImageView: the message fields
// plus a borrowed pointer to the pixels (an Aravis buffer, a renderer's
// frame). Its TopicDataType serialises exactly the CDR bytes the generated
// ImagePubSubType would for the same content (tests/dds/image_view_test.cpp),
// taking the pixels straight from the pointer: one 2 MB copy less per frame.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "nirtrack/dds/endpoint.h"
#include "nirtrack/msg/image.h"

namespace eprosima::fastdds::dds {
class TopicDataType;
}

namespace nirtrack::dds {

struct ImageView {
    msg::Image meta;                  // every field but data (meta.data() stays empty)
    const uint8_t* pixels = nullptr;  // meta.height_px() * meta.step_bytes() bytes, borrowed
    uint32_t size_bytes = 0;
};

// The TopicDataType (type name "nirtrack::msg::Image").
eprosima::fastdds::dds::TopicDataType* make_image_view_type();

class ImageViewWriter : public WriterBase {
public:
    static Result<std::unique_ptr<ImageViewWriter>> create(Participant& participant, const std::string& topic,
                                                           QosClass qos, const EndpointOptions& options = {});
    // Sets meta.header.seq (if assign_seq) and publishes; the pixels are
    // copied into the DDS payload during the call and may be reused after it.
    bool write(ImageView& view);

private:
    ImageViewWriter(Participant& participant, std::string topic)
        : WriterBase(participant, std::move(topic)) {}
    uint64_t next_seq_ = 0;
};

}  // namespace nirtrack::dds
