#include "nirtrack/dds/image_view_writer.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/NotEnoughMemoryException.h>
#include <fastrtps/rtps/common/SerializedPayload.h>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "nirtrack/msg/imagePubSubTypes.h"

namespace nirtrack::dds {

namespace rtps = eprosima::fastrtps::rtps;

namespace {

class ImageViewPubSubType : public eprosima::fastdds::dds::TopicDataType {
public:
    ImageViewPubSubType() {
        msg::ImagePubSubType reference;
        setName(reference.getName());
        m_typeSize = reference.m_typeSize;
        m_isGetKeyDefined = false;
    }
    bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
        const auto* view = static_cast<const ImageView*>(data);
        const msg::Image& m = view->meta;
        eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
        eprosima::fastcdr::Cdr ser(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                                   eprosima::fastcdr::Cdr::DDS_CDR);
        payload->encapsulation = ser.endianness() == eprosima::fastcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
        try {
            ser.serialize_encapsulation();
            // Member by member as the generated Image::serialize, data last.
            ser << m.header();
            ser << m.camera().c_str();
            ser << m.width_px();
            ser << m.height_px();
            ser << m.encoding().c_str();
            ser << m.step_bytes();
            ser << m.exposure_us();
            ser << m.gain();
            ser << m.device_stamp_ns();
            ser << static_cast<int32_t>(view->size_bytes);
            ser.serializeArray(view->pixels, view->size_bytes);
        } catch (eprosima::fastcdr::exception::NotEnoughMemoryException&) {
            return false;
        }
        payload->length = static_cast<uint32_t>(ser.getSerializedDataLength());
        return true;
    }
    bool deserialize(rtps::SerializedPayload_t*, void*) override { return false; }  // write-only type
    // Image is bounded (data <= 16 MiB), so on one host Fast DDS can share the
    // serialized sample with readers instead of copying it through a transport.
    bool is_bounded() const override { return true; }
    std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
        return [data]() -> uint32_t {
            const auto* view = static_cast<const ImageView*>(data);
            return static_cast<uint32_t>(msg::Image::getCdrSerializedSize(view->meta)) + view->size_bytes +
                   4u;
        };
    }
    void* createData() override { return new ImageView(); }
    void deleteData(void* data) override { delete static_cast<ImageView*>(data); }
    bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

}  // namespace

eprosima::fastdds::dds::TopicDataType* make_image_view_type() {
    return new ImageViewPubSubType();
}

Result<std::unique_ptr<ImageViewWriter>> ImageViewWriter::create(Participant& participant,
                                                                 const std::string& topic, QosClass qos,
                                                                 const EndpointOptions& options) {
    std::unique_ptr<ImageViewWriter> w(new ImageViewWriter(participant, dds_topic_name(topic)));
    Status s = w->init(make_image_view_type(), qos, options);
    if (!s) return Result<std::unique_ptr<ImageViewWriter>>(s);
    return Result<std::unique_ptr<ImageViewWriter>>(std::move(w));
}

bool ImageViewWriter::write(ImageView& view) {
    if (options_.assign_seq) view.meta.header().seq(next_seq_++);
    return write_raw(&view);
}

}  // namespace nirtrack::dds
