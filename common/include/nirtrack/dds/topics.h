// The topic catalogue: every nirtrack topic, its type and QoS class, in one
// table. docs/architecture.md shows the same table; tests check that they
// agree. Services refer to topics by these names; the CLI uses the table to
// pick reader QoS that matches the writers.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace nirtrack::dds {

// QoS classes of the architecture brief. Each maps to a pair of profiles in
// deploy/dds/profiles.xml ("nirtrack.<class>.writer" / ".reader").
enum class QosClass {
    kStream,            // images and depth: RELIABLE writer, KEEP_LAST small, volatile
    kStreamBestEffort,  // reader side only: displays that must never slow a stream down
    kState,             // calibration, descriptions: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1
    kTelemetry,         // markers, tools: RELIABLE, KEEP_LAST, deadline + liveliness
    kCommand,           // commands: RELIABLE, KEEP_ALL, volatile
    kStatus,            // system/status: RELIABLE, TRANSIENT_LOCAL, keyed, liveliness
    kBench,             // sim/* references: RELIABLE, KEEP_LAST, volatile
};

const char* qos_class_name(QosClass qos);  // "stream", "state", ...
bool parse_qos_class(std::string_view text, QosClass& qos);
// Profile name in deploy/dds/profiles.xml.
std::string qos_profile(QosClass qos, bool writer);

struct TopicInfo {
    const char* name;       // without the "nirtrack/" prefix, e.g. "nir/image"
    const char* type_name;  // DDS type name, e.g. "nirtrack::msg::Image"
    QosClass qos;
    const char* rate;  // nominal rate, for docs and `nirtrack hz`
    const char* producer;
    const char* consumers;
};

inline constexpr std::string_view kTopicPrefix = "nirtrack/";

const std::vector<TopicInfo>& topic_catalog();
// Accepts "nir/image" or "nirtrack/nir/image"; nullptr if not in the catalogue.
const TopicInfo* find_topic(std::string_view name);
// "nir/image" -> "nirtrack/nir/image"; names already prefixed (or starting with
// '/', meaning "exactly this DDS topic", slash removed) are kept.
std::string dds_topic_name(std::string_view name);

}  // namespace nirtrack::dds
