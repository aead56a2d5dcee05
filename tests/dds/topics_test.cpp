#include "nirtrack/dds/topics.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "nirtrack/dds/type_registry.h"

namespace nirtrack::dds {
namespace {

std::string read_file(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(Topics, EveryCatalogueTypeIsAGeneratedType) {
    for (const auto& t : topic_catalog()) {
        EXPECT_NE(find_message_type(t.type_name), nullptr) << t.name << " has unknown type " << t.type_name;
    }
}

TEST(Topics, NamesResolveWithOrWithoutPrefix) {
    ASSERT_NE(find_topic("nir/image"), nullptr);
    EXPECT_EQ(find_topic("nirtrack/nir/image"), find_topic("nir/image"));
    EXPECT_EQ(find_topic("nir/imag"), nullptr);
    EXPECT_EQ(dds_topic_name("nir/image"), "nirtrack/nir/image");
    EXPECT_EQ(dds_topic_name("nirtrack/nir/image"), "nirtrack/nir/image");
    EXPECT_EQ(dds_topic_name("/rt/chatter"), "rt/chatter");
}

TEST(Topics, EveryQosClassHasItsProfilesInTheXml) {
    const std::string xml = read_file(std::string(NIRTRACK_SOURCE_DIR) + "/deploy/dds/profiles.xml");
    ASSERT_FALSE(xml.empty());
    for (const auto& t : topic_catalog()) {
        EXPECT_NE(xml.find("\"" + qos_profile(t.qos, true) + "\""), std::string::npos) << t.name;
        EXPECT_NE(xml.find("\"" + qos_profile(t.qos, false) + "\""), std::string::npos) << t.name;
    }
    EXPECT_NE(xml.find("\"nirtrack.stream_best_effort.reader\""), std::string::npos);
}

TEST(Topics, ArchitectureDocListsEveryTopicWithTypeAndClass) {
    const std::string doc = read_file(std::string(NIRTRACK_SOURCE_DIR) + "/docs/architecture.md");
    ASSERT_FALSE(doc.empty());
    for (const auto& t : topic_catalog()) {
        std::string type = t.type_name;
        type = type.substr(type.rfind(':') + 1);
        const std::string row =
            "| `" + std::string(t.name) + "` | `" + type + "` | " + qos_class_name(t.qos) + " |";
        EXPECT_NE(doc.find(row), std::string::npos) << "docs/architecture.md lacks the row " << row;
    }
}

TEST(Topics, QosClassNamesRoundTrip) {
    for (QosClass q : {QosClass::kStream, QosClass::kStreamBestEffort, QosClass::kState, QosClass::kTelemetry,
                       QosClass::kCommand, QosClass::kStatus, QosClass::kBench}) {
        QosClass parsed;
        ASSERT_TRUE(parse_qos_class(qos_class_name(q), parsed));
        EXPECT_EQ(parsed, q);
    }
}

}  // namespace
}  // namespace nirtrack::dds
