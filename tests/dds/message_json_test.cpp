#include "nirtrack/dds/message_json.h"

#include <gtest/gtest.h>

#include <cmath>

#include "nirtrack/dds/type_registry.h"

namespace nirtrack::dds {
namespace {

TEST(MessageJson, FieldsInIdlOrderWithEnumsByName) {
    msg::MarkerArray a;
    a.header().stamp_ns(123);
    a.header().seq(7);
    a.header().frame_id("nir");
    a.markers().resize(1);
    a.markers()[0].id(3);
    a.markers()[0].state(msg::MARKER_OCCLUDED);
    a.markers()[0].position_nir_mm().z(150.5);
    a.markers()[0].u_px(std::nan(""));
    const Json j = to_json(a);
    EXPECT_EQ(j.begin().key(), "header");
    EXPECT_EQ(j["header"]["seq"], 7);
    EXPECT_EQ(j["header"]["frame_id"], "nir");
    EXPECT_EQ(j["markers"][0]["state"], "MARKER_OCCLUDED");
    EXPECT_EQ(j["markers"][0]["position_nir_mm"]["z"], 150.5);
    EXPECT_TRUE(j["markers"][0]["u_px"].is_null());  // NaN is not JSON
}

TEST(MessageJson, LongArraysAreSummarisedUnlessFull) {
    msg::Image image;
    image.data().assign(1000, 5);
    const Json short_form = to_json(image);
    EXPECT_EQ(short_form["data"]["length"], 1000);
    EXPECT_EQ(short_form["data"]["head"].size(), 16u);
    JsonOptions full;
    full.max_array_items = 0;
    EXPECT_EQ(to_json(image, full)["data"].size(), 1000u);
}

TEST(MessageJson, ArraysOfStructuresAreWhole) {
    msg::MarkerArray a;
    a.markers().resize(40);  // glints and candidates can make more than 16 markers
    a.markers()[39].id(39);
    const Json j = to_json(a);
    ASSERT_TRUE(j["markers"].is_array());
    EXPECT_EQ(j["markers"].size(), 40u);
    EXPECT_EQ(j["markers"][39]["id"], 39);
}

TEST(MessageJson, TextFormIsIndentedKeyValues) {
    msg::Header h;
    h.seq(4);
    h.frame_id("world");
    const std::string text = json_to_text(to_json(h));
    EXPECT_EQ(text, "stamp_ns: 0\nseq: 4\nframe_id: \"world\"\n");
}

TEST(TypeRegistry, KnowsEveryTopLevelTypeAndDecodes) {
    const MessageType* t = find_message_type("nirtrack::msg::ServiceStatus");
    ASSERT_NE(t, nullptr);
    msg::ServiceStatus s;
    s.instance("capture-nir");
    s.state(msg::SERVICE_DEGRADED);
    const Json j = t->to_json(&s, {});
    EXPECT_EQ(j["instance"], "capture-nir");
    EXPECT_EQ(j["state"], "SERVICE_DEGRADED");
    EXPECT_EQ(find_message_type("nirtrack::msg::Nope"), nullptr);
}

}  // namespace
}  // namespace nirtrack::dds
