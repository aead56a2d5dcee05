#include "nirtrack/capture/aravis_camera.h"

#include <arv.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <sstream>
#include <thread>

#include "nirtrack/capture/gige_discovery.h"
#include "nirtrack/common/camera_pixel_formats.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/tcp.h"

namespace nirtrack::capture {

// GigE Vision bootstrap registers (GigE Vision 2.x, table 28-1).
constexpr guint64 kHeartbeatTimeoutRegister = 0x0938;  // GevHeartbeatTimeout, ms
constexpr guint64 kControlChannelPrivilege = 0x0A00;   // CCP: reading it is a heartbeat

struct AravisCamera::Impl {
    ArvCamera* camera = nullptr;
    ArvStream* stream = nullptr;
    ArvBuffer* lent = nullptr;
    gulong lost_handler = 0;
    bool acquiring = false;
    // Heartbeats of our own, 4 per heartbeat timeout (Aravis sends one a second).
    std::thread heartbeat;
    std::mutex heartbeat_mutex;
    std::condition_variable heartbeat_wake;
    bool heartbeat_stop = false;

    void start_heartbeat(int period_ms) {
        heartbeat = std::thread([this, period_ms] {
            ArvDevice* device = arv_camera_get_device(camera);
            std::unique_lock<std::mutex> lock(heartbeat_mutex);
            while (!heartbeat_wake.wait_for(lock, std::chrono::milliseconds(period_ms),
                                            [this] { return heartbeat_stop; })) {
                lock.unlock();
                guint32 value = 0;
                arv_device_read_register(device, kControlChannelPrivilege, &value,
                                         nullptr);  // loss: Aravis signals it
                lock.lock();
            }
        });
    }
    void stop_heartbeat() {
        {
            std::lock_guard<std::mutex> lock(heartbeat_mutex);
            heartbeat_stop = true;
        }
        heartbeat_wake.notify_all();
        if (heartbeat.joinable()) heartbeat.join();
    }

    ~Impl() {
        stop_heartbeat();
        if (camera != nullptr && acquiring) arv_camera_stop_acquisition(camera, nullptr);
        if (stream != nullptr) {
            if (lent != nullptr) arv_stream_push_buffer(stream, lent);
            g_object_unref(stream);
        }
        if (camera != nullptr) {
            ArvDevice* device = arv_camera_get_device(camera);
            if (lost_handler != 0 && device != nullptr) g_signal_handler_disconnect(device, lost_handler);
            g_object_unref(camera);
        }
    }
};

namespace {

std::string take_error(GError*& error) {
    std::string m = error != nullptr ? error->message : "unknown error";
    if (error != nullptr) g_clear_error(&error);
    return m;
}

std::string number(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
}

using BoundsFn = void (*)(ArvCamera*, double*, double*, GError**);

// Empty if `value` lies within the bounds the camera reports for `feature`,
// else why not ("ExposureTime 2e+06 us is outside [10, 1e+06]").
std::string out_of_bounds(ArvCamera* camera, BoundsFn bounds, const std::string& feature,
                          const std::string& unit, double value) {
    GError* error = nullptr;
    double lo = 0, hi = 0;
    bounds(camera, &lo, &hi, &error);
    if (error != nullptr) return "cannot read " + feature + " bounds: " + take_error(error);
    if (value < lo || value > hi) {
        return feature + " " + number(value) + unit + " is outside [" + number(lo) + ", " + number(hi) + "]";
    }
    return "";
}

void on_control_lost(ArvDevice*, gpointer flag) {
    static_cast<std::atomic<bool>*>(flag)->store(true);
}

}  // namespace

std::vector<std::string> list_cameras() {
    arv_update_device_list();
    std::vector<std::string> out;
    for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
        out.push_back(std::string(arv_get_device_id(i)) + " at " + arv_get_device_address(i));
    }
    return out;
}

Result<std::unique_ptr<AravisCamera>> AravisCamera::open(const CameraSettings& s, bool* held_elsewhere) {
    if (held_elsewhere != nullptr) *held_elsewhere = false;
    using R = Result<std::unique_ptr<AravisCamera>>;
    std::unique_ptr<AravisCamera> cam(new AravisCamera());
    cam->impl_ = std::make_unique<Impl>();
    GError* error = nullptr;
    const std::string who = "camera '" + s.name + "' (" + s.id + ")";
    // Aravis opens by device id or address, and resolves a serial number only
    // through its device list, which waits out a fixed second of silence. So a
    // GigE camera is first looked for by a discovery of our own that returns at
    // its answer, then opened by address: Aravis asks that address alone.
    std::string open_as = s.id;
    if (!is_ipv4_address(s.id)) {
        if (auto found = find_gige_device(s.id, s.discovery_timeout_ms)) {
            open_as = found->address;
        } else if (!s.aravis_fallback) {
            return R::error(who + ": not found (no GigE Vision camera answered as '" + s.id + "' in " +
                            std::to_string(s.discovery_timeout_ms) + " ms)");
        } else {
            arv_update_device_list();
            for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
                const char* serial = arv_get_device_serial_nbr(i);
                if (s.id != arv_get_device_id(i) && serial != nullptr && s.id == serial)
                    open_as = arv_get_device_id(i);
            }
        }
    }
    cam->impl_->camera = arv_camera_new(open_as.c_str(), &error);
    if (cam->impl_->camera == nullptr) {
        std::string available;
        for (const auto& c : list_cameras()) available += (available.empty() ? "" : "; ") + c;
        return R::error(who + ": not found (" + take_error(error) +
                        "); cameras visible now: " + (available.empty() ? "none" : available));
    }
    ArvCamera* c = cam->impl_->camera;
    cam->is_gige_ = arv_camera_is_gv_device(c);
    const char* vendor = arv_camera_get_vendor_name(c, nullptr);
    const char* model = arv_camera_get_model_name(c, nullptr);
    const char* serial = arv_camera_get_device_serial_number(c, nullptr);
    cam->description_ = "camera '" + s.name + "' (" + (vendor ? vendor : "?") + " " + (model ? model : "?") +
                        " " + (serial ? serial : "?") + ", opened as " + s.id + ")";
    const std::string& d = cam->description_;
    auto fail = [&](const std::string& what) { return R::error(d + ": " + what); };

    // Pixel format: must be one the camera offers and one we understand.
    if (!mono_format_from_name(s.pixel_format)) {
        return fail("PixelFormat " + s.pixel_format +
                    " is not supported (Mono8, Mono12, Mono12Packed, Mono12p, Mono16)");
    }
    guint n_formats = 0;
    const char** formats = arv_camera_dup_available_pixel_formats_as_strings(c, &n_formats, &error);
    bool offered = false;
    std::string offered_list;
    for (guint i = 0; i < n_formats; ++i) {
        offered = offered || s.pixel_format == formats[i];
        offered_list += std::string(i ? ", " : "") + formats[i];
    }
    g_free(formats);
    if (error != nullptr) return fail("cannot read PixelFormat: " + take_error(error));
    if (!offered)
        return fail("PixelFormat " + s.pixel_format + " is not offered (camera has: " + offered_list + ")");

    // Region.
    gint sensor_w = 0, sensor_h = 0;
    arv_camera_get_sensor_size(c, &sensor_w, &sensor_h, &error);
    if (error != nullptr) return fail("cannot read SensorWidth/SensorHeight: " + take_error(error));
    const int w = s.width_px > 0 ? s.width_px : sensor_w - s.offset_x_px;
    const int h = s.height_px > 0 ? s.height_px : sensor_h - s.offset_y_px;
    if (s.offset_x_px < 0 || s.offset_y_px < 0 || w <= 0 || h <= 0 || s.offset_x_px + w > sensor_w ||
        s.offset_y_px + h > sensor_h) {
        return fail("region OffsetX " + std::to_string(s.offset_x_px) + " OffsetY " +
                    std::to_string(s.offset_y_px) + " Width " + std::to_string(w) + " Height " +
                    std::to_string(h) + " does not fit the " + std::to_string(sensor_w) + "x" +
                    std::to_string(sensor_h) + " sensor");
    }
    // Ranges of exposure, gain, frame rate.
    if (s.exposure_us) {
        if (auto e =
                out_of_bounds(c, arv_camera_get_exposure_time_bounds, "ExposureTime", " us", *s.exposure_us);
            !e.empty()) {
            return fail(e);
        }
    }
    if (s.gain) {
        if (auto e = out_of_bounds(c, arv_camera_get_gain_bounds, "Gain", "", *s.gain); !e.empty())
            return fail(e);
    }
    if (s.frame_rate_hz > 0) {
        if (auto e = out_of_bounds(c, arv_camera_get_frame_rate_bounds, "AcquisitionFrameRate", " Hz",
                                   s.frame_rate_hz);
            !e.empty()) {
            return fail(e);
        }
    }
    // Every value is checked (reads need no control); writing needs the camera's control.
    if (cam->is_gige_ && !arv_gv_device_is_controller(ARV_GV_DEVICE(arv_camera_get_device(c)))) {
        if (held_elsewhere != nullptr) *held_elsewhere = true;
        return fail(
            "another application controls the camera (one that died keeps it until the camera's heartbeat "
            "timeout, GevHeartbeatTimeout: the camera.heartbeat_timeout_ms that nirtrack-capture sets, "
            "else the camera's own, usually 3 s)");
    }
    // The heartbeat timeout first: from here on, a capture that dies frees the camera after it.
    if (cam->is_gige_ && s.heartbeat_timeout_ms > 0) {
        arv_device_write_register(arv_camera_get_device(c), kHeartbeatTimeoutRegister,
                                  static_cast<guint32>(s.heartbeat_timeout_ms), &error);
        if (error != nullptr)
            return fail("GevHeartbeatTimeout " + std::to_string(s.heartbeat_timeout_ms) +
                        " ms: " + take_error(error));
        cam->impl_->start_heartbeat(std::max(50, s.heartbeat_timeout_ms / 4));
    }
    // Apply. Stop a stream a killed client may have left running first.
    arv_camera_stop_acquisition(c, nullptr);
    arv_camera_set_acquisition_mode(c, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    if (error != nullptr) return fail("AcquisitionMode Continuous: " + take_error(error));
    arv_camera_set_pixel_format_from_string(c, s.pixel_format.c_str(), &error);
    if (error != nullptr) return fail("PixelFormat " + s.pixel_format + ": " + take_error(error));
    arv_camera_set_region(c, s.offset_x_px, s.offset_y_px, w, h, &error);
    if (error != nullptr) return fail("region: " + take_error(error));
    if (s.exposure_us) {
        arv_camera_set_exposure_time(c, *s.exposure_us, &error);
        if (error != nullptr) return fail("ExposureTime: " + take_error(error));
    }
    if (s.gain) {
        arv_camera_set_gain(c, *s.gain, &error);
        if (error != nullptr) return fail("Gain: " + take_error(error));
    }
    if (s.trigger_mode == "on") {
        arv_camera_set_trigger(c, s.trigger_source.c_str(), &error);
        if (error != nullptr)
            return fail("TriggerMode On / TriggerSource " + s.trigger_source + ": " + take_error(error));
    } else {
        arv_camera_clear_triggers(c, &error);
        if (error != nullptr) return fail("TriggerMode Off: " + take_error(error));
        if (s.frame_rate_hz > 0) {
            arv_camera_set_frame_rate(c, s.frame_rate_hz, &error);
            if (error != nullptr) return fail("AcquisitionFrameRate: " + take_error(error));
        }
    }
    if (cam->is_gige_) {
        if (s.packet_size > 0) {
            arv_camera_gv_set_packet_size(c, s.packet_size, &error);
        } else {
            arv_camera_gv_auto_packet_size(c, &error);
        }
        if (error != nullptr) return fail("GevSCPSPacketSize: " + take_error(error));
        cam->packet_size_ = static_cast<int>(arv_camera_gv_get_packet_size(c, nullptr));
    }
    cam->exposure_us_ = arv_camera_get_exposure_time(c, nullptr);
    cam->gain_ = arv_camera_get_gain(c, nullptr);
    // IEEE 1588 state of the camera's clock (SFNC PtpStatus; older GigE cameras: GevIEEE1588Status).
    for (const char* feature : {"PtpStatus", "GevIEEE1588Status"}) {
        if (!arv_camera_is_feature_available(c, feature, nullptr)) continue;
        GError* ptp_error = nullptr;
        const char* status = arv_camera_get_string(c, feature, &ptp_error);
        if (ptp_error != nullptr) {
            g_clear_error(&ptp_error);
            continue;
        }
        if (status != nullptr) cam->ptp_status_ = status;
        break;
    }

    ArvDevice* device = arv_camera_get_device(c);
    cam->impl_->lost_handler =
        g_signal_connect(device, "control-lost", G_CALLBACK(on_control_lost), &cam->lost_);

    cam->impl_->stream = arv_camera_create_stream(c, nullptr, nullptr, &error);
    if (cam->impl_->stream == nullptr) return fail("cannot create the stream: " + take_error(error));
    const guint payload = arv_camera_get_payload(c, &error);
    if (error != nullptr) return fail("PayloadSize: " + take_error(error));
    for (int i = 0; i < s.buffer_count; ++i)
        arv_stream_push_buffer(cam->impl_->stream, arv_buffer_new(payload, nullptr));
    return R(std::move(cam));
}

AravisCamera::~AravisCamera() = default;

void AravisCamera::abandon() {
    impl_->acquiring = false;
}

Status AravisCamera::start() {
    GError* error = nullptr;
    arv_camera_start_acquisition(impl_->camera, &error);
    if (error != nullptr) return Status::error(description_ + ": AcquisitionStart: " + take_error(error));
    impl_->acquiring = true;
    return Status::ok();
}

void AravisCamera::stop() {
    if (impl_->acquiring) arv_camera_stop_acquisition(impl_->camera, nullptr);
    impl_->acquiring = false;
}

AravisCamera::Pop AravisCamera::pop(int timeout_ms, CapturedFrame& frame) {
    if (impl_->lent != nullptr) release();
    ArvBuffer* b = arv_stream_timeout_pop_buffer(impl_->stream, static_cast<guint64>(timeout_ms) * 1000);
    if (b == nullptr) return Pop::kTimeout;
    impl_->lent = b;
    frame.arrival_ns = realtime_ns();
    const ArvBufferStatus status = arv_buffer_get_status(b);
    frame.complete = status == ARV_BUFFER_STATUS_SUCCESS;
    frame.status = frame.complete ? "" : std::to_string(static_cast<int>(status));
    size_t size = 0;
    frame.data = static_cast<const uint8_t*>(arv_buffer_get_data(b, &size));
    frame.size_bytes = size;
    frame.frame_id = arv_buffer_get_frame_id(b);
    frame.device_ns = static_cast<int64_t>(arv_buffer_get_timestamp(b));
    if (frame.complete && arv_buffer_get_payload_type(b) == ARV_BUFFER_PAYLOAD_TYPE_IMAGE) {
        frame.width_px = arv_buffer_get_image_width(b);
        frame.height_px = arv_buffer_get_image_height(b);
        const auto format =
            mono_format_from_pfnc(static_cast<uint32_t>(arv_buffer_get_image_pixel_format(b)));
        frame.format_known = format.has_value();
        frame.format = format.value_or(MonoFormat::kMono8);
    } else {
        frame.width_px = frame.height_px = 0;
    }
    return Pop::kFrame;
}

void AravisCamera::release() {
    if (impl_->lent != nullptr) {
        arv_stream_push_buffer(impl_->stream, impl_->lent);
        impl_->lent = nullptr;
    }
}

Status AravisCamera::set_exposure_us(double exposure_us) {
    const std::string e =
        out_of_bounds(impl_->camera, arv_camera_get_exposure_time_bounds, "ExposureTime", " us", exposure_us);
    if (!e.empty()) return Status::error(description_ + ": " + e);
    GError* error = nullptr;
    arv_camera_set_exposure_time(impl_->camera, exposure_us, &error);
    if (error != nullptr) return Status::error(description_ + ": ExposureTime: " + take_error(error));
    exposure_us_ = arv_camera_get_exposure_time(impl_->camera, nullptr);
    return Status::ok();
}

Status AravisCamera::set_gain(double gain) {
    const std::string e = out_of_bounds(impl_->camera, arv_camera_get_gain_bounds, "Gain", "", gain);
    if (!e.empty()) return Status::error(description_ + ": " + e);
    GError* error = nullptr;
    arv_camera_set_gain(impl_->camera, gain, &error);
    if (error != nullptr) return Status::error(description_ + ": Gain: " + take_error(error));
    gain_ = arv_camera_get_gain(impl_->camera, nullptr);
    return Status::ok();
}

AravisCamera::Statistics AravisCamera::statistics() const {
    Statistics st;
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(impl_->stream, &completed, &failures, &underruns);
    st.completed = completed;
    st.failures = failures;
    st.underruns = underruns;
    return st;
}

}  // namespace nirtrack::capture
