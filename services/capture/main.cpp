// nirtrack-capture: one GenICam camera (GigE Vision / USB3 Vision via
// Aravis) -> time-stamped Image frames on DDS. One instance per camera.
//
// The loop: open and configure the camera (every value checked, errors name
// the camera and feature), stream from a pre-allocated buffer pool, stamp each
// frame with its exposure middle on the host clock, publish. If the camera
// goes away (control lost, or no frame for reconnect.frame_timeout_ms), the
// service reports it, keeps retrying, and streams again as soon as the camera
// is back, without a restart. camera/control changes exposure and gain while
// running; the optional auto-exposure loop does it from marker intensities.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "nirtrack/capture/aravis_camera.h"
#include "nirtrack/capture/auto_exposure.h"
#include "nirtrack/capture/capture_options.h"
#include "nirtrack/capture/frame_timing.h"
#include "nirtrack/common/camera_pixel_formats.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/image_view_writer.h"
#include "nirtrack/dds/service.h"

namespace {

using namespace nirtrack;
using namespace nirtrack::capture;
using namespace nirtrack::dds;

struct PendingControl {
    msg::CameraControl command;
};

// A camera that is gone is released on a thread of its own: Aravis's
// release waits out GVCP timeouts for every request (9 s on the bench), and
// the capture loop must go on reconnecting and answering signals meanwhile.
std::atomic<int> g_abandoned{0};

void abandon_camera(std::unique_ptr<AravisCamera> camera) {
    camera->abandon();  // no AcquisitionStop to a device that is gone
    ++g_abandoned;
    std::thread([c = std::move(camera)]() mutable {
        c.reset();
        --g_abandoned;
    }).detach();
}

bool wait_for_abandoned_cameras(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (g_abandoned.load() > 0 && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return g_abandoned.load() == 0;
}

int run(ServiceContext& ctx, CaptureOptions& o) {
    FrameClock::Options clock_options;
    parse_clock_mode(o.timestamp_clock, clock_options.mode);
    parse_stamp_reference(o.timestamp_reference, clock_options.reference);
    clock_options.transfer_latency_ns = static_cast<int64_t>(o.transfer_latency_us * 1000);
    const ClockMode configured_clock = clock_options.mode;
    FrameClock clock(clock_options);
    FrameIdTracker ids;

    // Frames go out straight from the Aravis buffer (no copy into a message).
    auto writer = ImageViewWriter::create(ctx.participant, o.topic, QosClass::kStream);
    if (!writer) return log_error(writer.message()), 1;

    std::mutex control_mutex;
    std::deque<msg::CameraControl> controls;
    auto control_reader =
        Reader<msg::CameraControl>::create(ctx.participant, "camera/control", QosClass::kCommand,
                                           [&](const msg::CameraControl& c, const SampleMeta&) {
                                               if (c.camera().to_string() != o.camera.name)
                                                   return;  // keyed: another camera's command
                                               std::lock_guard<std::mutex> lock(control_mutex);
                                               controls.push_back(c);
                                           });
    if (!control_reader) return log_error(control_reader.message()), 1;

    std::mutex peaks_mutex;
    std::vector<float> latest_peaks;
    bool peaks_fresh = false;
    std::atomic<bool> auto_enabled{o.auto_exposure_enabled};
    AutoExposure auto_exposure(o.auto_options);
    std::unique_ptr<Reader<msg::MarkerArray>> marker_reader;
    auto subscribe_markers = [&]() -> Status {
        if (marker_reader) return Status::ok();
        auto r = Reader<msg::MarkerArray>::create(ctx.participant, o.marker_topic, QosClass::kTelemetry,
                                                  [&](const msg::MarkerArray& a, const SampleMeta&) {
                                                      std::lock_guard<std::mutex> lock(peaks_mutex);
                                                      latest_peaks.clear();
                                                      for (const auto& m : a.markers()) {
                                                          if (m.state() == msg::MARKER_TRACKING)
                                                              latest_peaks.push_back(m.peak_intensity());
                                                      }
                                                      peaks_fresh = true;
                                                  });
        if (!r) return r.status();
        marker_reader = std::move(*r);
        return Status::ok();
    };
    if (o.auto_exposure_enabled) {
        if (Status st = subscribe_markers(); !st) return log_error(st.message()), 1;
    }

    ImageView view;
    std::vector<uint16_t> mono16;  // a 12-bit frame as mono16 (reused)
    msg::Image& image = view.meta;
    image.camera(o.camera.name);
    image.header().frame_id(o.frame_id);
    std::unique_ptr<AravisCamera> camera;
    bool ever_connected = false;
    int64_t last_frame_ns = 0;
    uint64_t reported_underruns = 0;  // of the current stream
    RateLimitedLog retry_log(5'000'000'000);
    const int64_t started_ns = monotonic_ns();

    // Once the camera has answered as GigE Vision, reconnects look for it by GigE discovery only:
    // found within one resend (0.2 s) of answering again, not after Aravis's device list.
    CameraSettings settings = o.camera;
    while (!stop_requested()) {
        if (!camera) {
            bool held_elsewhere = false;
            auto opened = AravisCamera::open(settings, &held_elsewhere);
            if (!opened) {
                // A camera another capture still holds (it died: the camera frees it at its heartbeat
                // timeout) is worth waiting for; anything else at start is final.
                const bool wait_for_control =
                    held_elsewhere && monotonic_ns() - started_ns < int64_t(o.control_wait_ms) * 1'000'000;
                if (wait_for_control) {
                    retry_log.log(LogLevel::kWarn, opened.message() + "; trying again");
                    wait_for_stop(std::chrono::milliseconds(o.retry_interval_ms));
                    continue;
                }
                if (!ever_connected && !o.wait_for_camera_at_start) {
                    log_error(opened.message());
                    return 1;  // unknown camera or bad feature value: nothing keeps running
                }
                ctx.status.report_error(opened.message(), msg::SERVICE_ERROR);
                retry_log.log(LogLevel::kWarn, "camera not available, retrying every " +
                                                   std::to_string(o.retry_interval_ms) +
                                                   " ms: " + opened.message());
                wait_for_stop(std::chrono::milliseconds(o.retry_interval_ms));
                continue;
            }
            camera = std::move(*opened);
            if (camera->is_gige()) settings.aravis_fallback = false;
            if (Status st = camera->start(); !st) {
                ctx.status.report_error(st.message(), msg::SERVICE_ERROR);
                abandon_camera(std::move(camera));  // its release may wait out GVCP timeouts too
                wait_for_stop(std::chrono::milliseconds(o.retry_interval_ms));
                continue;
            }
            if (ever_connected) {
                ctx.status.add_count("camera.reconnects");
                log_info("camera back: " + camera->description());
            } else {
                log_info("streaming from " + camera->description() + ", exposure " +
                         std::to_string(camera->exposure_us()) + " us, gain " +
                         std::to_string(camera->gain()) +
                         (camera->packet_size() > 0 ? ", packet size " + std::to_string(camera->packet_size())
                                                    : ""));
            }
            ever_connected = true;
            ids.reset();
            clock.reset();
            clock.set_mode(resolve_clock_mode(configured_clock, camera->ptp_status()));
            // The transfer model is GigE Vision's.
            clock.set_link(camera->is_gige() ? o.link_mbit_s : 0.0, camera->packet_size());
            log_info(std::string("time stamps: ") +
                     (clock.mode() == ClockMode::kHostClock
                          ? "the camera's clock is host time"
                          : "the camera's own clock, its offset estimated from the frames' arrival") +
                     " (PtpStatus " + (camera->ptp_status().empty() ? "absent" : camera->ptp_status()) + ")");
            reported_underruns = 0;
            last_frame_ns = monotonic_ns();
            ctx.status.set_state(msg::SERVICE_RUNNING);
        }

        // Commands between frames (one thread drives the camera).
        {
            std::deque<msg::CameraControl> todo;
            {
                std::lock_guard<std::mutex> lock(control_mutex);
                todo.swap(controls);
            }
            for (const auto& c : todo) {
                ctx.status.add_count("control.commands");
                Status st;
                if (c.set_exposure()) st = camera->set_exposure_us(c.exposure_us());
                if (st && c.set_gain()) st = camera->set_gain(c.gain());
                if (c.set_auto_exposure()) {
                    auto_enabled = c.auto_exposure();
                    if (c.target_peak_min() > 0 && c.target_peak_max() > c.target_peak_min()) {
                        AutoExposure::Options ao = o.auto_options;
                        ao.target_min_dn = c.target_peak_min();
                        ao.target_max_dn = c.target_peak_max();
                        auto_exposure = AutoExposure(ao);
                    }
                    if (auto_enabled) {
                        if (Status s2 = subscribe_markers(); !s2) st = s2;
                    }
                }
                if (!st) {
                    ctx.status.add_count("control.rejected");
                    ctx.status.report_error("command " + std::to_string(c.command_id()) + " from " +
                                            c.issuer().to_string() + ": " + st.message());
                    log_warn("command " + std::to_string(c.command_id()) + " rejected: " + st.message());
                } else {
                    log_info("command " + std::to_string(c.command_id()) + " from " + c.issuer().to_string() +
                             ": exposure " + std::to_string(camera->exposure_us()) + " us, gain " +
                             std::to_string(camera->gain()) + (auto_enabled ? ", auto exposure on" : ""));
                }
            }
        }
        if (auto_enabled) {
            std::vector<float> peaks;
            bool fresh = false;
            {
                std::lock_guard<std::mutex> lock(peaks_mutex);
                fresh = peaks_fresh;
                peaks_fresh = false;
                peaks = latest_peaks;
            }
            if (fresh) {
                if (auto next = auto_exposure.update(peaks, camera->exposure_us())) {
                    if (camera->set_exposure_us(*next)) ctx.status.add_count("auto_exposure.changes");
                }
            }
        }

        CapturedFrame frame;
        if (camera->pop(100, frame) == AravisCamera::Pop::kTimeout) {
            const bool lost =
                camera->lost() || monotonic_ns() - last_frame_ns > int64_t(o.frame_timeout_ms) * 1'000'000;
            if (lost) {
                const std::string why = camera->lost()
                                            ? "control lost"
                                            : "no frame for " + std::to_string(o.frame_timeout_ms) + " ms";
                ctx.status.add_count("camera.lost");
                ctx.status.report_error(camera->description() + ": " + why + "; reconnecting",
                                        msg::SERVICE_ERROR);
                log_warn(camera->description() + ": " + why + "; reconnecting");
                abandon_camera(std::move(camera));
            }
            continue;
        }
        last_frame_ns = monotonic_ns();
        ctx.status.add_count("frames.received");
        if (!frame.complete || frame.width_px <= 0) {
            ctx.status.add_count("frames.incomplete");
            camera->release();
            continue;
        }
        if (!frame.format_known) {  // the camera's format changed behind our back
            ctx.status.add_count("frames.unsupported_format");
            camera->release();
            continue;
        }
        const size_t pixels = static_cast<size_t>(frame.width_px) * frame.height_px;
        const size_t bytes = mono_payload_bytes(frame.format, pixels);  // on the wire
        if (frame.size_bytes < bytes) {
            ctx.status.add_count("frames.incomplete");
            camera->release();
            continue;
        }
        // Gaps in the ids of complete frames: lost or incomplete frames (the id
        // of an incomplete buffer cannot be trusted).
        if (const uint64_t missing = ids.observe(frame.frame_id); missing > 0) {
            ctx.status.add_count("frames.missing", missing);
            log_debug("frame id " + std::to_string(frame.frame_id) + ": " + std::to_string(missing) +
                      " missing before it");
        }
        image.width_px(static_cast<uint32_t>(frame.width_px));
        image.height_px(static_cast<uint32_t>(frame.height_px));
        // Mono8 and Mono16 as they come; the 12-bit formats as mono16, the value in the top bits.
        const bool mono8 = frame.format == MonoFormat::kMono8;
        const uint8_t* pixels_out = frame.data;
        size_t out_bytes = bytes;
        if (frame.format != MonoFormat::kMono8 && frame.format != MonoFormat::kMono16) {
            mono16.resize(pixels);
            mono_to_mono16(frame.format, frame.data, pixels, mono16.data());
            pixels_out = reinterpret_cast<const uint8_t*>(mono16.data());
            out_bytes = pixels * 2;
        }
        image.step_bytes(static_cast<uint32_t>(frame.width_px * (mono8 ? 1 : 2)));
        image.encoding(mono8 ? "mono8" : "mono16");
        image.exposure_us(camera->exposure_us());
        image.gain(camera->gain());
        image.device_stamp_ns(frame.device_ns);
        image.header().stamp_ns(clock.stamp(frame.device_ns, frame.arrival_ns, camera->exposure_us(), bytes));
        view.pixels = pixels_out;
        view.size_bytes = static_cast<uint32_t>(out_bytes);
        const bool published = (*writer)->write(view);  // copies the pixels into the DDS payload
        camera->release();
        if (published) ctx.status.add_count("frames.published");
        ctx.status.record_latency_ns(realtime_ns() - frame.arrival_ns);  // capture -> published
        if (o.debug_processing_delay_ms > 0)
            std::this_thread::sleep_for(std::chrono::milliseconds(o.debug_processing_delay_ms));
        // Aravis counts every packet that found no free buffer.
        const AravisCamera::Statistics st = camera->statistics();
        if (st.underruns > reported_underruns) {
            ctx.status.add_count("stream.packet_underruns", st.underruns - reported_underruns);
            reported_underruns = st.underruns;
        }
    }
    if (camera) camera->stop();
    // A lost camera still being let go of (GVCP timeouts) must not hold up the
    // exit, and must not run into the process's static destructors either.
    if (!wait_for_abandoned_cameras(std::chrono::milliseconds(500))) {
        log_warn("exiting while a lost camera is still being released (its GVCP requests time out)");
        ctx.status.stop();
        std::fflush(nullptr);
        std::_Exit(0);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-capture";
    def.summary =
        "Streams one GenICam camera (GigE Vision or USB3 Vision, through Aravis) as time-stamped Image\n"
        "frames on DDS: configures pixel format, region, exposure, gain, frame rate and trigger from its\n"
        "config (every value checked against the camera), survives the camera going away, and takes\n"
        "exposure/gain commands on camera/control. One instance per camera. See docs/cameras.md.";
    CaptureOptions options;
    def.declare = [&](ConfigSchema& s) { options.declare(s); };
    def.validate = [&] { return options.validate(); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--camera", "camera.id", &a, "ID", "camera id, serial or address");
        args.alias_for_key("--name", "camera.name", &a, "NAME", "camera name");
        args.alias_for_key("--topic", "camera.topic", &a, "TOPIC", "frame topic");
        args.alias_for_key("--exposure", "camera.exposure_us", &a, "US", "exposure time");
        args.alias_for_key("--gain", "camera.gain", &a, "GAIN", "gain");
    };
    def.run = [&](ServiceContext& ctx) { return run(ctx, options); };
    return run_service(argc, argv, def);
}
