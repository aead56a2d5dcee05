// nirtrack-probe: publishes or receives checkable test traffic (frames,
// marker arrays, a durable registration) through the real DDS layer. Used by
// the integration tests, the transport benchmark and the first demo; it is a
// full service (config, status, signals) like every other.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/probe/probe_options.h"
#include "nirtrack/probe/probe_traffic.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::dds;
using probe::ProbeOptions;

bool done_by_time(const ProbeOptions& o, int64_t start_ns) {
    return o.duration_s > 0 && monotonic_ns() - start_ns > static_cast<int64_t>(o.duration_s * 1e9);
}

int run_publish(ServiceContext& ctx, const ProbeOptions& o) {
    std::unique_ptr<Writer<msg::Image>> images;
    std::unique_ptr<Writer<msg::MarkerArray>> markers;
    std::unique_ptr<Writer<msg::Registration>> registration;
    if (o.image_rate_hz > 0) {
        auto w = Writer<msg::Image>::create(ctx.participant, o.image_topic, QosClass::kStream);
        if (!w) return log_error(w.message()), 1;
        images = std::move(*w);
    }
    if (o.marker_rate_hz > 0) {
        auto w = Writer<msg::MarkerArray>::create(ctx.participant, o.marker_topic, QosClass::kTelemetry);
        if (!w) return log_error(w.message()), 1;
        markers = std::move(*w);
    }
    if (!o.registration.empty()) {
        auto w =
            Writer<msg::Registration>::create(ctx.participant, "calibration/registration", QosClass::kState);
        if (!w) return log_error(w.message()), 1;
        registration = std::move(*w);
        msg::Registration r;
        r.header().stamp_ns(realtime_ns());
        r.header().frame_id("nir");
        r.name(o.registration);
        r.transform().parent_frame("nir");
        r.transform().child_frame("plenoptic");
        r.transform().translation_mm().x(12.5);
        r.transform().rotation().w(1.0);
        r.view_count(20);
        r.version("probe");
        registration->write(r);
        log_info("published registration '" + o.registration + "'");
    }
    const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o.wait_timeout_s * 1000));
    if (o.wait_readers > 0) {
        if ((images && !images->wait_for_readers(o.wait_readers, timeout)) ||
            (markers && !markers->wait_for_readers(o.wait_readers, timeout))) {
            log_error("no reader matched within " + std::to_string(o.wait_timeout_s) + " s");
            return 1;
        }
        wait_for_stop(std::chrono::milliseconds(o.settle_ms));
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);

    msg::Image image;
    if (images) probe::init_test_image(image, o.width_px, o.height_px);
    msg::MarkerArray array;
    const int64_t image_period = o.image_rate_hz > 0 ? static_cast<int64_t>(1e9 / o.image_rate_hz) : 0;
    const int64_t marker_period = o.marker_rate_hz > 0 ? static_cast<int64_t>(1e9 / o.marker_rate_hz) : 0;
    const int64_t start = monotonic_ns();
    int64_t next_image = start, next_marker = start;
    int64_t images_sent = 0, markers_sent = 0;
    auto more = [&](int64_t sent, bool have) { return have && (o.count == 0 || sent < o.count); };
    while (!stop_requested() && !done_by_time(o, start) &&
           (more(images_sent, bool(images)) || more(markers_sent, bool(markers)))) {
        int64_t now = monotonic_ns();
        if (more(images_sent, bool(images)) && now >= next_image) {
            probe::stamp_test_image(image, static_cast<uint64_t>(images_sent), realtime_ns());
            images->write(image);  // assigns header.seq = images_sent
            ++images_sent;
            next_image += image_period;
        }
        if (more(markers_sent, bool(markers)) && now >= next_marker) {
            probe::fill_test_markers(array, o.marker_count, realtime_ns());
            markers->write(array);
            ++markers_sent;
            next_marker += marker_period;
        }
        int64_t wake = INT64_MAX;
        if (more(images_sent, bool(images))) wake = std::min(wake, next_image);
        if (more(markers_sent, bool(markers))) wake = std::min(wake, next_marker);
        now = monotonic_ns();
        if (wake != INT64_MAX && wake > now)
            std::this_thread::sleep_for(std::chrono::nanoseconds(wake - now));
    }
    log_info("published " + std::to_string(images_sent) + " frames and " + std::to_string(markers_sent) +
             " marker arrays");
    // Stay up (reliable resends, durable state) until linger passes or a stop.
    if (!registration || o.count != 0 || o.duration_s > 0) {
        wait_for_stop(std::chrono::milliseconds(o.linger_ms));
    } else {
        while (!wait_for_stop(std::chrono::seconds(1))) {
        }
    }
    return 0;
}

struct StreamReport {
    int64_t received = 0;
    int64_t first_seq = -1, last_seq = -1;
    int64_t corrupt = 0;
    probe::LatencyStats latency;
    double max_error_mm = 0.0;
};

nlohmann::ordered_json report_json(const StreamReport& r, const Endpoint* e) {
    nlohmann::ordered_json j;
    j["received"] = r.received;
    j["first_seq"] = r.first_seq;
    j["last_seq"] = r.last_seq;
    j["lost"] = e ? e->stats().lost.load() : 0;
    j["corrupt"] = r.corrupt;
    j["incompatible_qos"] = e ? e->stats().incompatible_qos.load() : 0;
    const double p50 = r.latency.percentile_ms(0.5);
    j["latency_p50_ms"] = std::isfinite(p50) ? nlohmann::ordered_json(p50) : nullptr;
    const double p99 = r.latency.percentile_ms(0.99);
    j["latency_p99_ms"] = std::isfinite(p99) ? nlohmann::ordered_json(p99) : nullptr;
    const double mx = r.latency.max_ms();
    j["latency_max_ms"] = std::isfinite(mx) ? nlohmann::ordered_json(mx) : nullptr;
    return j;
}

int run_subscribe(ServiceContext& ctx, const ProbeOptions& o) {
    StreamReport image_report, marker_report;
    std::mutex mutex;
    std::string registration_name;
    std::unique_ptr<Reader<msg::Image>> images;
    std::unique_ptr<Reader<msg::MarkerArray>> markers;
    std::unique_ptr<Reader<msg::Registration>> registration;
    if (o.image_rate_hz > 0) {
        EndpointOptions eo;
        eo.profile_override = o.reader_profile;
        auto r = Reader<msg::Image>::create(
            ctx.participant, o.image_topic, QosClass::kStream,
            [&](const msg::Image& image, const SampleMeta& meta) {
                std::lock_guard<std::mutex> lock(mutex);
                ++image_report.received;
                if (image_report.first_seq < 0)
                    image_report.first_seq = static_cast<int64_t>(image.header().seq());
                image_report.last_seq = static_cast<int64_t>(image.header().seq());
                image_report.latency.samples_ns.push_back(meta.reception_ns - image.header().stamp_ns());
                ctx.status.record_latency_ns(meta.reception_ns - image.header().stamp_ns());
                const std::string problem = o.check_pixels ? probe::check_test_image(image) : std::string();
                if (!problem.empty()) {
                    ++image_report.corrupt;
                    log_warn(problem);
                }
            },
            eo);
        if (!r) return log_error(r.message()), 1;
        images = std::move(*r);
    }
    if (o.marker_rate_hz > 0) {
        auto r = Reader<msg::MarkerArray>::create(
            ctx.participant, o.marker_topic, QosClass::kTelemetry,
            [&](const msg::MarkerArray& array, const SampleMeta& meta) {
                std::lock_guard<std::mutex> lock(mutex);
                ++marker_report.received;
                if (marker_report.first_seq < 0)
                    marker_report.first_seq = static_cast<int64_t>(array.header().seq());
                marker_report.last_seq = static_cast<int64_t>(array.header().seq());
                marker_report.latency.samples_ns.push_back(meta.reception_ns - array.header().stamp_ns());
                const double error = probe::marker_error_mm(array);
                marker_report.max_error_mm = std::max(marker_report.max_error_mm, error);
                if (array.markers().size() != o.marker_count) ++marker_report.corrupt;
                if (o.print_markers) {
                    std::printf("seq %6llu  latency %6.3f ms ",
                                static_cast<unsigned long long>(array.header().seq()),
                                static_cast<double>(meta.reception_ns - array.header().stamp_ns()) / 1e6);
                    for (const auto& m : array.markers()) {
                        std::printf(" | id %u (%7.2f, %7.2f, %7.2f) mm", m.id(), m.position_nir_mm().x(),
                                    m.position_nir_mm().y(), m.position_nir_mm().z());
                    }
                    std::printf("  error %.3f mm\n", error);
                    std::fflush(stdout);
                }
            });
        if (!r) return log_error(r.message()), 1;
        markers = std::move(*r);
    }
    if (o.expect_registration) {
        auto r =
            Reader<msg::Registration>::create(ctx.participant, "calibration/registration", QosClass::kState,
                                              [&](const msg::Registration& reg, const SampleMeta&) {
                                                  std::lock_guard<std::mutex> lock(mutex);
                                                  registration_name = reg.name().to_string();
                                              });
        if (!r) return log_error(r.message()), 1;
        registration = std::move(*r);
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);

    const int64_t start = monotonic_ns();
    const int64_t wait_ns = static_cast<int64_t>(o.wait_timeout_s * 1e9);
    bool timed_out = false;
    for (;;) {
        if (wait_for_stop(std::chrono::milliseconds(20)) || done_by_time(o, start)) break;
        std::lock_guard<std::mutex> lock(mutex);
        const bool images_done = !images || (o.count > 0 && image_report.received >= o.count);
        const bool markers_done = !markers || (o.count > 0 && marker_report.received >= o.count);
        const bool reg_done = !registration || !registration_name.empty();
        if (o.count > 0 && images_done && markers_done && reg_done) break;
        if (o.count == 0 && o.duration_s == 0 && !images && !markers && reg_done) break;
        // Without a count, run until stopped or duration; with one, until the
        // last expected sample is overdue.
        const int64_t last_expected =
            static_cast<int64_t>(std::max(o.image_rate_hz > 0 ? o.count / o.image_rate_hz : 0.0,
                                          o.marker_rate_hz > 0 ? o.count / o.marker_rate_hz : 0.0) *
                                 1e9);
        if ((o.count > 0 || registration) && monotonic_ns() - start > wait_ns + last_expected) {
            timed_out = true;
            break;
        }
    }

    nlohmann::ordered_json report;
    {
        std::lock_guard<std::mutex> lock(mutex);
        report["timed_out"] = timed_out;
        if (images) report["images"] = report_json(image_report, images.get());
        if (markers) {
            report["markers"] = report_json(marker_report, markers.get());
            report["markers"]["max_error_mm"] = marker_report.max_error_mm;
        }
        if (registration) report["registration"] = registration_name;
    }
    // Stop callbacks before printing.
    images.reset();
    markers.reset();
    registration.reset();
    if (o.report_file.empty()) {
        std::cout << report.dump() << std::endl;
    } else {
        std::ofstream(o.report_file) << report.dump(2) << "\n";
    }
    return timed_out ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-probe";
    def.summary =
        "Publishes or receives checkable test traffic -- 2048x1088 frames, marker arrays, a durable\n"
        "registration -- over the real DDS layer, and reports counts, loss, corruption and latency\n"
        "as JSON. Used by the integration tests, bench/transport and the first demo.";
    ProbeOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& assignments) {
        args.alias_for_key("--mode", "probe.mode", &assignments, "publish|subscribe", "what to do");
        args.alias_for_key("--count", "probe.count", &assignments, "N", "samples per stream");
        args.alias_for_key("--report", "probe.report_file", &assignments, "FILE", "JSON summary file");
    };
    def.run = [&](ServiceContext& ctx) {
        return options.mode == "publish" ? run_publish(ctx, options) : run_subscribe(ctx, options);
    };
    return run_service(argc, argv, def);
}
