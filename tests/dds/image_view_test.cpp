#include <fastrtps/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <thread>

#include "nirtrack/dds/image_view_writer.h"
#include "nirtrack/msg/imagePubSubTypes.h"

namespace nirtrack::dds {
namespace {

msg::Image sample_image(uint32_t w, uint32_t h) {
    msg::Image m;
    m.header().stamp_ns(1797177082525000000LL);
    m.header().seq(77);
    m.header().frame_id("nir");
    m.camera("nir");
    m.width_px(w);
    m.height_px(h);
    m.encoding("mono8");
    m.step_bytes(w);
    m.exposure_us(50000.0);
    m.gain(40.0);
    m.device_stamp_ns(123);
    m.data().resize(static_cast<size_t>(w) * h);
    for (size_t i = 0; i < m.data().size(); ++i) m.data()[i] = static_cast<uint8_t>(i * 7 + 3);
    return m;
}

TEST(ImageView, SerialisesTheSameBytesAsTheGeneratedType) {
    for (auto [w, h] : {std::pair{5u, 3u}, {2048u, 1088u}, {1u, 1u}}) {
        msg::Image image = sample_image(w, h);
        ImageView view;
        view.meta = image;
        view.meta.data().clear();
        view.pixels = image.data().data();
        view.size_bytes = static_cast<uint32_t>(image.data().size());
        msg::ImagePubSubType generated;
        std::unique_ptr<eprosima::fastdds::dds::TopicDataType> ours(make_image_view_type());
        EXPECT_EQ(std::string(ours->getName()), generated.getName());
        const uint32_t size = generated.getSerializedSizeProvider(&image)();
        EXPECT_EQ(ours->getSerializedSizeProvider(&view)(), size);
        eprosima::fastrtps::rtps::SerializedPayload_t a(size + 64), b(size + 64);
        ASSERT_TRUE(generated.serialize(&image, &a));
        ASSERT_TRUE(ours->serialize(&view, &b));
        ASSERT_EQ(a.length, b.length);
        EXPECT_EQ(a.encapsulation, b.encapsulation);
        EXPECT_EQ(0, std::memcmp(a.data, b.data, a.length)) << w << "x" << h;
        // And it decodes as an ordinary Image.
        msg::Image back;
        ASSERT_TRUE(generated.deserialize(&b, &back));
        EXPECT_EQ(back, image);
    }
}

TEST(ImageView, ReadersReceiveOrdinaryImages) {
    ParticipantOptions po;
    po.domain_id = 46;
    po.profiles_file = std::string(NIRTRACK_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    auto p = Participant::create(po);
    ASSERT_TRUE(p);
    // Reader in another participant: a participant registers one type per name.
    auto q = Participant::create(po);
    ASSERT_TRUE(q);
    auto reader = Reader<msg::Image>::create(**q, "nir/image", QosClass::kStream);
    ASSERT_TRUE(reader);
    auto writer = ImageViewWriter::create(**p, "nir/image", QosClass::kStream);
    ASSERT_TRUE(writer) << writer.message();
    ASSERT_TRUE((*writer)->wait_for_readers(1, std::chrono::milliseconds(5000)));
    msg::Image image = sample_image(640, 480);
    ImageView view;
    view.meta = image;
    view.meta.data().clear();
    view.pixels = image.data().data();
    view.size_bytes = static_cast<uint32_t>(image.data().size());
    ASSERT_TRUE((*writer)->write(view));
    msg::Image got;
    bool received = false;
    for (int i = 0; i < 500 && !received; ++i) {
        received = (*reader)->take(got);
        if (!received) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_TRUE(received);
    EXPECT_EQ(got.header().seq(), 0u);  // assigned by the writer
    EXPECT_EQ(got.data(), image.data());
    EXPECT_EQ(got.width_px(), 640u);
}

}  // namespace
}  // namespace nirtrack::dds
