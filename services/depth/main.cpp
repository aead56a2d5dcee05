// nirtrack-depth: virtual depth from raw plenoptic frames (plenoptic/raw) by
// multi-baseline matching of the micro-images, metric depth with the camera
// description's model, and the organized depth image (plenoptic/depth),
// point cloud (plenoptic/points) and total-focus image
// (plenoptic/total_focus), stamped with the raw frame's exposure. Dense
// (every lens) or targeted (only lenses near tracking/depth_requests). All
// the logic is in DepthPipeline (nirtrack/depth/depth_pipeline.h); this file
// moves messages.
#include <chrono>
#include <string>
#include <vector>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/depth/depth_pipeline.h"
#include "nirtrack/depth/export.h"
#include "nirtrack/depth/options.h"
#include "nirtrack/msg/calibration.h"
#include "nirtrack/msg/image.h"
#include "nirtrack/msg/tracking.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::depth;

int run(ServiceContext& ctx, const DepthOptions& o) {
    StatusReporter& status = ctx.status;
    DepthPipeline pipeline(
        o, [&](const std::string& name, uint64_t n) { status.add_count(name, n); },
        [&](const std::string& name, uint64_t v) { status.set_count(name, v); },
        [&](const std::string& m) { status.report_error(m); });
    if (Status st = pipeline.start(); !st) return log_error(st.message()), 1;
    log_info("depth backend: " + pipeline.engine_note());

    auto depth_writer =
        Writer<msg::DepthImage>::create(ctx.participant, "plenoptic/depth", QosClass::kStream);
    auto points_writer =
        Writer<msg::PointCloud>::create(ctx.participant, "plenoptic/points", QosClass::kStream);
    auto focus_writer =
        Writer<msg::Image>::create(ctx.participant, "plenoptic/total_focus", QosClass::kStream);
    if (!depth_writer || !points_writer || !focus_writer)
        return log_error("cannot create the depth writers"), 1;
    ReaderSet readers;
    auto keep = [&](auto r) { return readers.keep(std::move(r)); };
    if (!keep(Reader<msg::Image>::create(
            ctx.participant, o.raw_topic, QosClass::kStream,
            [&](const msg::Image& image, const SampleMeta&) { pipeline.push_frame(image); })) ||
        !keep(Reader<msg::DepthRequest>::create(ctx.participant, "tracking/depth_requests",
                                                QosClass::kTelemetry,
                                                [&](const msg::DepthRequest& r, const SampleMeta&) {
                                                    pipeline.set_requests(r, realtime_ns());
                                                }))) {
        return 1;
    }
    // The camera's own description, unless a file gives it; the calibrated one.
    if (!pipeline.has_description_file() &&
        !keep(Reader<msg::PlenopticDescription>::create(
            ctx.participant, "plenoptic/description", QosClass::kState,
            [&](const msg::PlenopticDescription& d, const SampleMeta&) { pipeline.offer_description(d); }))) {
        return 1;
    }
    if (o.calibration_topic &&
        !keep(Reader<msg::PlenopticDescription>::create(
            ctx.participant, "calibration/plenoptic", QosClass::kState,
            [&](const msg::PlenopticDescription& d, const SampleMeta&) { pipeline.offer_calibrated(d); }))) {
        return 1;
    }
    status.set_state(msg::SERVICE_RUNNING);
    log_info("depth from " + o.raw_topic + " (" + to_string(o.mode) + ", scale " + std::to_string(o.scale) +
             ", " + std::to_string(o.threads) + " threads)");
    DepthFrameOutputs out;
    while (!stop_requested()) {
        if (!pipeline.process_next(std::chrono::milliseconds(200), out)) continue;
        if (out.total_focus) (*focus_writer)->write(*out.total_focus);
        (*depth_writer)->write(out.image);
        (*points_writer)->write(out.points);
        status.record_latency_ns(out.compute_ns);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-depth";
    def.summary =
        "The plenoptic depth service: virtual depth of every micro-lens by multi-baseline matching of raw\n"
        "micro-images (CPU or CUDA backend), metric depth with the camera description's model, an organized\n"
        "depth image (plenoptic/depth), a point cloud (plenoptic/points) and a total-focus image\n"
        "(plenoptic/total_focus) per raw frame, stamped with its exposure. Dense or targeted (only near\n"
        "tracking/depth_requests).\n"
        "  nirtrack-depth export --raw FILE --description FILE --out FILE.pcd|.ply   writes a point cloud "
        "(PCL),\n"
        "  and optionally depth and confidence maps (PNG); the description is YAML or a Raytrix RayCalibData "
        "XML.\n"
        "See docs/depth.md.";
    DepthOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.validate = [&] { return options.validate(); };
    def.add_arguments = DepthOptions::add_arguments;
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    if (argc >= 2 && std::string(argv[1]) == "export") return nirtrack::depth::run_export(argc - 1, argv + 1);
    return run_service(argc, argv, def);
}
