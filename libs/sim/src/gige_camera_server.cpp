#include "nirtrack/sim/gige_camera_server.h"

#include <arv.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "nirtrack/common/camera_pixel_formats.h"
#include "nirtrack/common/clock.h"
#include "nirtrack/common/gige_link.h"
#include "nirtrack/common/log.h"

namespace nirtrack::sim {

namespace {
constexpr guint32 kStreamPacketSizeRegister =
    0x0d04;                                          // GigE Vision bootstrap: GevSCPSPacketSize (low 16 bits)
constexpr guint32 kPtpStatusRegister = 0x400;        // PtpStatus in the bench's GenICam description
constexpr guint32 kStreamHostPortRegister = 0x0d00;  // GigE Vision bootstrap: GevSCPHostPort (low 16 bits)

// Aravis's fake camera wakes for a frame on a multiple of its period of host real time, in whole
// microseconds (arv_fake_camera_get_sleep_time_for_next_frame, Aravis 0.8.26). The real time of the
// slot it woke for, not of the moment it woke: the bench's frame grid then follows the slots one for
// one, however late the thread was scheduled.
int64_t slot_wall_ns(uint64_t period_us) {
    const int64_t wall = realtime_ns();
    if (period_us == 0) return wall;
    const uint64_t now_us = static_cast<uint64_t>(wall) / 1000;
    return static_cast<int64_t>((now_us - now_us % period_us) * 1000);
}
}  // namespace

struct GigeCameraServer::Impl {
    GigeCameraOptions options;
    FrameRenderer render;
    ArvGvFakeCamera* gv = nullptr;
    std::string xml_path;
    std::atomic<uint64_t> frames{0};
    // The last frame's slot and the stream's host port: a later frame of the same stream whose slot
    // is more than one period on means the camera missed the slots between (its render and send
    // took too long). A new port is a new stream (a new client or acquisition).
    int64_t last_slot = -1;
    guint32 last_port = 0;
    uint64_t last_period_us = 0;

    ~Impl() {
        if (gv != nullptr) g_object_unref(gv);
        if (!xml_path.empty()) std::filesystem::remove(xml_path);
    }

    static void fill(ArvBuffer* buffer, void* self_ptr, guint32 exposure_us, guint32 gain,
                     ArvPixelFormat format) {
        auto* self = static_cast<Impl*>(self_ptr);
        const int64_t started_ns = monotonic_ns();
        size_t size = 0;
        auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
        const int w = arv_buffer_get_image_width(buffer);
        const int h = arv_buffer_get_image_height(buffer);
        const MonoFormat mono =
            mono_format_from_pfnc(static_cast<uint32_t>(format)).value_or(MonoFormat::kMono8);
        guint32 ox = 0, oy = 0, period_us = 0;
        ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(self->gv);
        arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_X_OFFSET, &ox);
        arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, &oy);
        arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US, &period_us);
        const bool triggered = !arv_fake_camera_is_in_free_running_mode(fake);
        if (data == nullptr || w <= 0 || h <= 0) return;
        // (The fake camera sized the buffer by the payload, w x h x bits / 8 rounded down, as here.)
        const size_t payload = mono_payload_bytes(mono, static_cast<size_t>(w) * h);
        const uint64_t slot_period_us =
            triggered ? static_cast<uint64_t>(1e6 / self->options.frame_rate_hz) : period_us;
        const int64_t slot_ns = slot_wall_ns(slot_period_us);
        guint32 port = 0;
        arv_fake_camera_read_register(fake, kStreamHostPortRegister, &port);
        // (A new stream, a new period or a trigger in between starts the count again.)
        if (!triggered && slot_period_us > 0) {
            const int64_t slot = slot_ns / (static_cast<int64_t>(slot_period_us) * 1000);
            if (port == self->last_port && slot_period_us == self->last_period_us && self->last_slot >= 0 &&
                slot - self->last_slot > 1 && self->options.on_missed_slots)
                self->options.on_missed_slots(static_cast<uint64_t>(slot - self->last_slot - 1));
            self->last_slot = slot;
        } else {
            self->last_slot = -1;
        }
        self->last_port = port;
        self->last_period_us = slot_period_us;
        FrameRequest request{data,
                             w,
                             h,
                             static_cast<int>(ox),
                             static_cast<int>(oy),
                             static_cast<double>(exposure_us),
                             static_cast<double>(gain),
                             slot_ns,
                             static_cast<double>(period_us),
                             triggered,
                             mono};
        const RenderedFrame rendered = self->render(request);
        // On a modelled link the frame leaves once its payload would have crossed it after the
        // exposure (the fake camera sends the packets when this returns).
        if (self->options.link_mbit_s > 0) {
            guint32 packet = 0;
            arv_fake_camera_read_register(fake, kStreamPacketSizeRegister, &packet);
            const int64_t leave =
                rendered.exposure_end_wall_ns +
                gige_transfer_ns(payload, static_cast<int>(packet & 0xffff), self->options.link_mbit_s);
            const int64_t wait = leave - realtime_ns();
            if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
        }
        const double took_us = 1e-3 * static_cast<double>(monotonic_ns() - started_ns);
        if (!triggered && period_us > 0 && took_us > period_us && self->options.on_overrun)
            self->options.on_overrun(took_us, static_cast<double>(period_us));
        arv_buffer_set_timestamp(buffer, static_cast<guint64>(rendered.stamp_ns));
        arv_buffer_set_system_timestamp(buffer, static_cast<guint64>(realtime_ns()));
        ++self->frames;
    }
};

const GigeCameraOptions& GigeCameraServer::options() const {
    return impl_->options;
}
uint64_t GigeCameraServer::frames_served() const {
    return impl_->frames.load();
}
GigeCameraServer::GigeCameraServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GigeCameraServer::~GigeCameraServer() = default;

Result<std::unique_ptr<GigeCameraServer>> GigeCameraServer::start(const GigeCameraOptions& options,
                                                                  FrameRenderer render) {
    using R = Result<std::unique_ptr<GigeCameraServer>>;
    auto impl = std::make_unique<Impl>();
    impl->options = options;
    impl->render = std::move(render);
    // Aravis wants the GenICam description as a file.
    impl->xml_path = (std::filesystem::temp_directory_path() /
                      ("nirtrack-genicam-" + std::to_string(getpid()) + "-" + options.serial + ".xml"))
                         .string();
    {
        std::ofstream out(impl->xml_path);
        out << bench_camera_genicam_xml();
        if (!out) return R::error("cannot write the GenICam description to " + impl->xml_path);
    }
    impl->gv =
        arv_gv_fake_camera_new_full(options.address.c_str(), options.serial.c_str(), impl->xml_path.c_str());
    if (impl->gv == nullptr || !arv_gv_fake_camera_is_running(impl->gv)) {
        return R::error(
            "cannot serve camera '" + options.serial + "' on " + options.address +
            " (is the address on a local interface? deploy/bench-network.sh adds 127.0.0.2.. to lo; "
            "is another bench already serving it?)");
    }
    ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(impl->gv);
    auto write_string = [&](guint32 address, const std::string& text, size_t length) {
        std::string padded = text.substr(0, length - 1);
        padded.resize(length, '\0');
        arv_fake_camera_write_memory(fake, address, static_cast<guint32>(length), padded.data());
    };
    write_string(0x48, "nirtrack", 32);
    write_string(0x68, options.model, 32);
    write_string(0x88, "nirtrack-sim", 32);
    write_string(0xa8, options.info, 48);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, options.sensor_width_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, options.sensor_height_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, options.sensor_width_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, options.sensor_height_px);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_X_OFFSET, 0);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, 0);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, ARV_PIXEL_FORMAT_MONO_8);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_EXPOSURE_TIME_US,
                                   static_cast<guint32>(options.exposure_us));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_GAIN_RAW,
                                   static_cast<guint32>(options.gain));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                   static_cast<guint32>(1e6 / options.frame_rate_hz));
    arv_fake_camera_set_trigger_frequency(fake, options.frame_rate_hz);
    arv_fake_camera_write_register(fake, kPtpStatusRegister, options.ptp_synchronised ? 1 : 0);
    arv_fake_camera_set_fill_pattern(fake, &Impl::fill, impl.get());
    log_info("serving GigE Vision camera '" + options.serial + "' (" +
             std::to_string(options.sensor_width_px) + "x" + std::to_string(options.sensor_height_px) +
             ") on " + options.address);
    return R(std::unique_ptr<GigeCameraServer>(new GigeCameraServer(std::move(impl))));
}

namespace {
// The request's region of a full sensor image whose pixels are `bits` deep (8 or 12), in its format.
template <typename Src>
void store_region(const Src* full, int full_w, int full_h, int bits, const FrameRequest& r) {
    const size_t n = static_cast<size_t>(r.width_px) * r.height_px;
    const auto at = [&](int x, int y) {
        return static_cast<unsigned>(
            full[static_cast<size_t>(std::min(full_h - 1, y + r.offset_y_px)) * full_w +
                 std::min(full_w - 1, x + r.offset_x_px)]);
    };
    if (r.format == MonoFormat::kMono8) {
        for (int y = 0; y < r.height_px; ++y)
            for (int x = 0; x < r.width_px; ++x)
                r.data[static_cast<size_t>(y) * r.width_px + x] =
                    static_cast<uint8_t>(bits == 8 ? at(x, y) : at(x, y) >> 4);
        return;
    }
    // 12-bit values first: an 8-bit sensor's code v is 16 v (its render is 8-bit).
    thread_local std::vector<uint16_t> v12;
    v12.resize(n);
    for (int y = 0; y < r.height_px; ++y)
        for (int x = 0; x < r.width_px; ++x)
            v12[static_cast<size_t>(y) * r.width_px + x] =
                static_cast<uint16_t>(bits == 8 ? at(x, y) << 4 : at(x, y));
    switch (r.format) {
        case MonoFormat::kMono12Packed:
        case MonoFormat::kMono12p:
            pack_mono12(r.format, v12.data(), n, r.data);
            return;
        case MonoFormat::kMono12:
        case MonoFormat::kMono16:
            for (size_t i = 0; i < n; ++i) {
                // Mono16: the full 16-bit range (8-bit: v x 257; 12-bit: v << 4 | v >> 8).
                const unsigned v = r.format == MonoFormat::kMono12 ? v12[i]
                                   : bits == 8                     ? (v12[i] >> 4) * 257u
                                                                   : (v12[i] << 4 | v12[i] >> 8);
                r.data[2 * i] = static_cast<uint8_t>(v & 0xffu);
                r.data[2 * i + 1] = static_cast<uint8_t>(v >> 8);
            }
            return;
        default:
            return;
    }
}
}  // namespace

void copy_region(const std::vector<uint8_t>& full, int full_w, int full_h, const FrameRequest& r) {
    store_region(full.data(), full_w, full_h, 8, r);
}

void copy_region12(const std::vector<uint16_t>& full, int full_w, int full_h, const FrameRequest& r) {
    store_region(full.data(), full_w, full_h, 12, r);
}

}  // namespace nirtrack::sim
