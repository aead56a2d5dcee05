#include "nirtrack/dds/topics.h"

namespace nirtrack::dds {

namespace {
constexpr std::pair<std::string_view, QosClass> kQosNames[] = {
    {"stream", QosClass::kStream},   {"stream_best_effort", QosClass::kStreamBestEffort},
    {"state", QosClass::kState},     {"telemetry", QosClass::kTelemetry},
    {"command", QosClass::kCommand}, {"status", QosClass::kStatus},
    {"bench", QosClass::kBench},
};
}  // namespace

const char* qos_class_name(QosClass qos) {
    for (const auto& [name, value] : kQosNames) {
        if (value == qos) return name.data();
    }
    return "?";
}

bool parse_qos_class(std::string_view text, QosClass& qos) {
    for (const auto& [name, value] : kQosNames) {
        if (name == text) {
            qos = value;
            return true;
        }
    }
    return false;
}

std::string qos_profile(QosClass qos, bool writer) {
    return std::string("nirtrack.") + qos_class_name(qos) + (writer ? ".writer" : ".reader");
}

const std::vector<TopicInfo>& topic_catalog() {
    static const std::vector<TopicInfo> kTopics = {
        {"nir/image", "nirtrack::msg::Image", QosClass::kStream, "20 Hz", "capture (nir) / sim",
         "track, calibrate, record, console"},
        {"plenoptic/raw", "nirtrack::msg::Image", QosClass::kStream, "5 Hz", "capture (plenoptic) / sim",
         "depth, record"},
        {"plenoptic/depth", "nirtrack::msg::DepthImage", QosClass::kStream, "5 Hz", "depth",
         "track, calibrate, record"},
        {"plenoptic/points", "nirtrack::msg::PointCloud", QosClass::kStream, "5 Hz", "depth", "record"},
        {"plenoptic/total_focus", "nirtrack::msg::Image", QosClass::kStream, "1 Hz", "depth",
         "calibrate, record, console (console.image_topic)"},
        {"plenoptic/description", "nirtrack::msg::PlenopticDescription", QosClass::kState, "on change",
         "sim / calibrate", "depth, calibrate, record"},
        {"calibration/camera", "nirtrack::msg::CameraCalibration", QosClass::kState, "on change", "calibrate",
         "track, depth, record"},
        {"calibration/registration", "nirtrack::msg::Registration", QosClass::kState, "on change",
         "calibrate", "track, record"},
        {"calibration/plenoptic", "nirtrack::msg::PlenopticDescription", QosClass::kState, "on change",
         "calibrate", "depth, record"},
        {"calibration/progress", "nirtrack::msg::CalibrationProgress", QosClass::kStatus, "per view",
         "calibrate", "console, CLI"},
        {"tracking/markers", "nirtrack::msg::MarkerArray", QosClass::kTelemetry, "per NIR frame", "track",
         "robot, record, console, capture (auto exposure)"},
        {"tracking/tools", "nirtrack::msg::ToolPoseArray", QosClass::kTelemetry, "per NIR frame", "track",
         "robot, record, console"},
        {"tracking/commands", "nirtrack::msg::TrackerCommand", QosClass::kCommand, "on demand",
         "console, CLI, robot", "track"},
        {"tracking/depth_requests", "nirtrack::msg::DepthRequest", QosClass::kTelemetry, "per NIR frame",
         "track", "depth"},
        {"camera/control", "nirtrack::msg::CameraControl", QosClass::kCommand, "on demand", "console, CLI",
         "capture"},
        {"system/status", "nirtrack::msg::ServiceStatus", QosClass::kStatus, "1 Hz", "every service",
         "CLI status, launch, console"},
        {"sim/ground_truth", "nirtrack::msg::GroundTruth", QosClass::kBench, "20 Hz", "sim",
         "eval (bench only)"},
        {"sim/robot", "nirtrack::msg::RobotPose", QosClass::kBench, "100 Hz", "sim",
         "eval, calibrate (robot registration)"},
        {"sim/optical_tracker", "nirtrack::msg::OpticalTrackerPose", QosClass::kBench, "60 Hz", "sim",
         "eval"},
    };
    return kTopics;
}

const TopicInfo* find_topic(std::string_view name) {
    if (name.substr(0, kTopicPrefix.size()) == kTopicPrefix) name.remove_prefix(kTopicPrefix.size());
    for (const auto& t : topic_catalog()) {
        if (name == t.name) return &t;
    }
    return nullptr;
}

std::string dds_topic_name(std::string_view name) {
    if (!name.empty() && name.front() == '/') return std::string(name.substr(1));
    if (name.substr(0, kTopicPrefix.size()) == kTopicPrefix) return std::string(name);
    return std::string(kTopicPrefix) + std::string(name);
}

}  // namespace nirtrack::dds
