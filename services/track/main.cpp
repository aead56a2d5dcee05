// nirtrack-track: the real-time core. Tracks NIRF markers in every NIR frame
// (nir/image), fuses plenoptic depth (plenoptic/depth) late but at its own
// exposure time, and publishes tracking/markers, tracking/tools and
// tracking/depth_requests per NIR frame. Calibration comes from files and
// from the durable calibration topics (a service started later gets it at
// once); commands (tracking/commands) add, remove, reset and auto-detect
// markers and are acknowledged in system/status. All the logic is in
// TrackingPipeline (pipeline.h); this file moves messages.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "nirtrack/calibration/calibration_files.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"
#include "nirtrack/track/pipeline.h"
#include "nirtrack/track/track_options.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::track;

int run(ServiceContext& ctx, TrackOptions& o) {
    std::vector<tool::ToolDefinition> tools;
    if (!o.tool_file.empty()) {
        auto t = tool::load_tool_definitions(o.tool_file);
        if (!t) return log_error(t.message()), 1;
        tools = std::move(*t);
        log_info("tools: " + std::to_string(tools.size()) + " from " + o.tool_file);
    }
    for (const tool::ToolDefinition& t : tools) {
        if (t.layout_tolerance_mm <= 0 || o.pipeline.tools_pose_anchor != PoseAnchor::kAuto) continue;
        char b[200];
        std::snprintf(b, sizeof b,
                      "tool %s: layout known to +-%.3g mm, %.2g %% of its size: its pose z is %s",
                      t.name.c_str(), t.layout_tolerance_mm, 100 * tool::relative_layout_tolerance(t),
                      pose_z_tied_to_depth(PoseAnchor::kAuto, t)
                          ? "tied to the depth (tools.pose_anchor auto)"
                          : "taken as the calibration gives it (tools.pose_anchor auto)");
        log_info(b);
    }
    StatusReporter& status = ctx.status;
    TrackingPipeline pipeline(
        o.pipeline, std::move(tools),
        [&status](const std::string& name, uint64_t d) { status.add_count(name, d); },
        [&status](const std::string& name, uint64_t v) { status.set_count(name, v); });
    RateLimitedLog frame_log, depth_log, calibration_log;
    auto calibration_sample = [&](const Status& st, const std::string& what) {
        if (!st) {
            calibration_log.log(LogLevel::kError, st.message());
            status.report_error(st.message(), msg::SERVICE_RUNNING);
        } else {
            log_info("calibration: " + what + " -> " + pipeline.calibration_summary());
        }
    };
    for (const std::string& path : o.calibration_files) {
        auto f = calibration::read_calibration_file(path);
        if (!f) {
            calibration_sample(f.status(), path);
            continue;
        }
        calibration_sample(f->is_camera ? pipeline.set_camera_calibration(f->camera)
                                        : pipeline.set_registration(f->registration),
                           path);
    }

    auto markers_writer =
        Writer<msg::MarkerArray>::create(ctx.participant, "tracking/markers", QosClass::kTelemetry);
    auto tools_writer =
        Writer<msg::ToolPoseArray>::create(ctx.participant, "tracking/tools", QosClass::kTelemetry);
    auto requests_writer =
        Writer<msg::DepthRequest>::create(ctx.participant, "tracking/depth_requests", QosClass::kTelemetry);
    if (!markers_writer || !tools_writer || !requests_writer)
        return log_error("cannot create the tracking writers"), 1;

    std::vector<std::unique_ptr<ReaderBase>> readers;
    auto keep = [&](auto result) -> bool {
        if (!result) {
            log_error(result.message());
            return false;
        }
        readers.push_back(std::move(*result));
        return true;
    };
    if (o.calibration_topics) {
        if (!keep(Reader<msg::CameraCalibration>::create(
                ctx.participant, "calibration/camera", QosClass::kState,
                [&](const msg::CameraCalibration& c, const SampleMeta&) {
                    calibration_sample(pipeline.set_camera_calibration(c),
                                       "calibration/camera " + c.camera().to_string());
                })) ||
            !keep(Reader<msg::Registration>::create(
                ctx.participant, "calibration/registration", QosClass::kState,
                [&](const msg::Registration& r, const SampleMeta&) {
                    calibration_sample(pipeline.set_registration(r),
                                       "calibration/registration " + r.name().to_string());
                }))) {
            return 1;
        }
    }
    if (!keep(Reader<msg::PlenopticDescription>::create(
            ctx.participant, "plenoptic/description", QosClass::kState,
            [&](const msg::PlenopticDescription& d, const SampleMeta&) {
                pipeline.set_plenoptic_description(d);
            }))) {
        return 1;
    }
    if (!keep(Reader<msg::TrackerCommand>::create(ctx.participant, "tracking/commands", QosClass::kCommand,
                                                  [&](const msg::TrackerCommand& c, const SampleMeta&) {
                                                      status.add_count("commands.received");
                                                      pipeline.queue_command(c);
                                                  }))) {
        return 1;
    }
    std::atomic<int64_t> last_depth_update_ns{0};
    std::atomic<int64_t> last_depth_arrival_ns{0};  // monotonic; 0 before the first depth frame
    std::atomic<bool> first_frame{false};
    const auto depth_fused = [&](DepthOutputs& out) {  // on arrival, or after the next NIR frame
        last_depth_update_ns = out.update_ns;
        status.set_count("depth.update_us_last", static_cast<uint64_t>(out.update_ns / 1000));
        if (out.publish_markers) (*markers_writer)->write(out.markers);
    };
    if (!keep(Reader<msg::DepthImage>::create(ctx.participant, o.depth_topic, QosClass::kStream,
                                              [&](const msg::DepthImage& d, const SampleMeta&) {
                                                  DepthOutputs out;
                                                  const Status st = pipeline.process_depth(d, out);
                                                  if (!st) {
                                                      depth_log.log(LogLevel::kWarn, st.message());
                                                      return;
                                                  }
                                                  last_depth_arrival_ns = monotonic_ns();
                                                  if (!out.deferred) depth_fused(out);
                                              }))) {
        return 1;
    }
    if (!keep(Reader<msg::Image>::create(
            ctx.participant, o.image_topic, QosClass::kStream,
            [&](const msg::Image& image, const SampleMeta& meta) {
                if (!first_frame.exchange(true)) log_info("first frame on " + o.image_topic);
                FrameOutputs out;
                const Status st = pipeline.process_frame(image, meta.reception_ns, out);
                if (out.depth_processed) {
                    if (out.depth_error.empty()) {
                        depth_fused(out.depth);
                    } else {
                        depth_log.log(LogLevel::kWarn, out.depth_error);
                    }
                }
                if (!st) {
                    frame_log.log(LogLevel::kWarn, st.message());
                    return;
                }
                if (out.publish_markers) {
                    out.markers.processing_latency_ns(realtime_ns() - meta.reception_ns);
                    (*markers_writer)->write(out.markers);
                    status.record_latency_ns(out.markers.processing_latency_ns());
                }
                if (out.publish_tools) (*tools_writer)->write(out.tools);
                if (out.publish_requests) (*requests_writer)->write(out.requests);
                for (const CommandResult& r : out.commands) {
                    status.set_count("commands.last_id", r.command_id);
                    if (r.accepted) {
                        log_info(r.message);
                    } else {
                        log_warn(r.message);
                        status.report_error(r.message, msg::SERVICE_RUNNING);
                    }
                }
            }))) {
        return 1;
    }

    log_info("tracking " + o.image_topic + " (mode " + to_string(o.pipeline.mode) + ", init " +
             to_string(o.pipeline.init) + "); " + pipeline.calibration_summary());
    // Health: 2D only without calibration; depth stale.
    std::string last_health = "(starting)";
    while (!wait_for_stop(std::chrono::milliseconds(250))) {
        std::string health;
        if (!pipeline.calibration_ready()) {
            health = "2D only: no usable calibration (" + pipeline.calibration_summary() + ")";
        } else if (!pipeline.depth_available()) {
            health = "2D only: no depth frame yet on " + o.depth_topic;
        } else if (last_depth_arrival_ns > 0 &&
                   static_cast<double>(monotonic_ns() - last_depth_arrival_ns) * 1e-6 >
                       o.pipeline.depth_stale_ms) {
            // The depth service stopped or fell behind: z is held from the last depth (hybrid).
            health = "depth stale: no frame on " + o.depth_topic + " for more than " +
                     std::to_string(static_cast<int>(o.pipeline.depth_stale_ms)) +
                     " ms; z held from the last one";
        }
        if (health.empty()) {
            status.set_state(msg::SERVICE_RUNNING);
        } else {
            status.set_state(msg::SERVICE_DEGRADED);
        }
        if (health != last_health) {
            if (!health.empty()) {
                log_warn(health);
                status.report_error(health, msg::SERVICE_DEGRADED);
            } else if (last_health.rfind("depth stale", 0) == 0) {
                log_info("depth back on " + o.depth_topic + ": full 3D again");
            } else {
                log_info("3D available: " + pipeline.calibration_summary());
            }
            status.clear_error(last_health);  // the 2D-only condition has changed
            last_health = health;
        }
    }
    readers.clear();
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-track";
    def.shm_segment_mb = 16;  // it sends markers and requests only: starts ~0.4 s sooner than with 128 MB
    def.summary =
        "The tracker: follows NIRF markers in every NIR frame (blob tests as ViSP vpDot2, "
        "intensity-weighted\n"
        "sub-pixel centres, motion model, gated global association, tracking/occluded/lost states), adds\n"
        "plenoptic depth at its own exposure time in a per-marker 3D Kalman filter, fits tool poses, and\n"
        "publishes tracking/markers, tracking/tools and tracking/depth_requests per frame. See "
        "docs/tracking.md.";
    TrackOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.validate = [&] { return options.validate(); };
    def.add_arguments = TrackOptions::add_arguments;
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    return run_service(argc, argv, def);
}
