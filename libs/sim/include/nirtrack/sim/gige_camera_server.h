// One virtual camera served as a real GigE Vision device on a loopback
// address, through Aravis's fake GigE Vision camera (ArvGvFakeCamera) with
// the bench's own GenICam description (genicam/nirtrack_bench_camera.xml).
//
// Clients (nirtrack-capture, arv-viewer, any GenICam tool) discover it and set
// Width, Height, OffsetX/Y, PixelFormat (Mono8, Mono12, Mono12Packed, Mono12p, Mono16), ExposureTime, Gain,
// AcquisitionFrameRate and TriggerMode/Source like on the real camera; each
// frame is rendered when Aravis asks for it, with the exposure and gain the
// client set. The frame's time stamp is the middle of its exposure on the
// simulation clock. Aravis's fake camera paces frames on multiples of the
// frame period, so cameras at 20 Hz and 5 Hz expose together every 4th NIR
// frame.
//
// Several cameras need several loopback addresses (127.0.0.1, 127.0.0.2, ...;
// GVCP listens on port 3956 of each). deploy/bench-network.sh adds them (root).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nirtrack/common/camera_pixel_formats.h"
#include "nirtrack/common/result.h"

namespace nirtrack::sim {

struct GigeCameraOptions {
    std::string address = "127.0.0.1";  // loopback address to serve on
    std::string serial = "NIR";         // Aravis device id: "nirtrack-<model>-<serial>"
    std::string model = "bench-nir";    // DeviceModelName (no spaces: it is part of the id)
    std::string info;                   // DeviceManufacturerInfo (scenario, seed)
    int sensor_width_px = 2048;
    int sensor_height_px = 1088;
    double frame_rate_hz = 20.0;  // wall-clock rate (simulation rate x speed factor)
    double exposure_us = 50000.0;
    double gain = 40.0;
    bool ptp_synchronised = true;  // PtpStatus Slave (stamps are host time) or Disabled (the camera's own)
    double link_mbit_s = 0.0;      // > 0: a frame is sent once its payload would have crossed this link
    // Called when a free-running frame's render and transfer together take longer than its frame
    // period: the camera then misses its next frame slot and serves fewer frames than the client
    // asked for. Arguments: what the frame took and the period, in microseconds.
    std::function<void(double took_us, double period_us)> on_overrun;
    // Called when a free-running stream's frame comes more than one period after the last: the
    // camera missed that many slots (its render, transfer and send took longer than the period).
    std::function<void(uint64_t slots)> on_missed_slots;
};

// What the server needs from the bench to fill a frame.
struct FrameRequest {
    uint8_t* data;  // width x height pixels in `format` (mono_payload_bytes of them)
    int width_px, height_px;
    int offset_x_px, offset_y_px;
    double exposure_us;
    double gain;
    int64_t wall_ns;         // host real time of the frame slot (the trigger), not of the render's start
    double frame_period_us;  // the client's AcquisitionFrameRate as a period (free running)
    bool triggered;          // TriggerMode On: the frame came from a trigger, not the period
    MonoFormat format;       // the client's PixelFormat
};
// What the bench says of a frame it filled.
struct RenderedFrame {
    int64_t stamp_ns = 0;              // the buffer's time stamp: the exposure middle, by the camera's clock
    int64_t exposure_end_wall_ns = 0;  // host real time when its exposure ends (the link's transfer starts)
};
// Fills the frame.
using FrameRenderer = std::function<RenderedFrame(const FrameRequest&)>;

// Copies the request's region of a full 8-bit sensor image (full_w x full_h) into its buffer, in
// its pixel format: the 12-bit formats as 16 v, Mono16 as 257 v.
void copy_region(const std::vector<uint8_t>& full, int full_w, int full_h, const FrameRequest& r);
// The same from a 12-bit sensor image (values 0..4095): Mono8 as its top 8 bits, Mono16 as
// v << 4 | v >> 8.
void copy_region12(const std::vector<uint16_t>& full, int full_w, int full_h, const FrameRequest& r);

class GigeCameraServer {
public:
    static Result<std::unique_ptr<GigeCameraServer>> start(const GigeCameraOptions& options,
                                                           FrameRenderer render);
    ~GigeCameraServer();
    const GigeCameraOptions& options() const;
    uint64_t frames_served() const;

    struct Impl;

private:
    explicit GigeCameraServer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// The GenICam XML (embedded at build time).
const char* bench_camera_genicam_xml();

}  // namespace nirtrack::sim
