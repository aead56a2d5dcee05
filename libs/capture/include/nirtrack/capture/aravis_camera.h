// A GenICam camera through Aravis (GigE Vision or USB3 Vision), configured
// from CameraSettings with every value checked against what the camera
// reports before anything is set: an error names the camera and the feature
// ("camera 'nir' (nirtrack bench-nir T3 at 127.0.0.3): ExposureTime 2000000 us
// is outside [10, 1000000]"), and a camera that fails to configure is closed
// again, never left half-configured.
//
// Streaming uses a pool of `buffer_count` buffers allocated once; pop() lends
// one frame's buffer until release(). Thread-safety: one thread drives a
// camera (the capture loop); lost() may be read from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/common/camera_pixel_formats.h"
#include "nirtrack/common/result.h"

namespace nirtrack::capture {

struct CameraSettings {
    std::string id;            // Aravis device id ("vendor-model-serial"), serial number or IP address
    std::string name = "nir";  // our name for it (messages, logs)
    std::string pixel_format =
        "Mono8";  // Mono8, Mono12, Mono12Packed, Mono12p or Mono16 (camera_pixel_formats.h)
    int offset_x_px = 0, offset_y_px = 0;
    int width_px = 0, height_px = 0;  // 0: the full sensor
    // Unset: the camera's current value (camera ranges differ: Aravis's fake
    // camera takes gain 0..10, a Basler acA2040-90umNIR 0..24 dB). Set: checked
    // against the camera's range, then applied (the paper used 50,000 us and 40).
    std::optional<double> exposure_us;
    std::optional<double> gain;
    double frame_rate_hz = 20.0;       // 0: leave the camera's rate alone
    std::string trigger_mode = "off";  // off (free running) or on
    std::string trigger_source = "Line0";
    int buffer_count = 8;
    int packet_size = 0;  // GigE: 0 = negotiate the largest that works
    // GigE: the camera's heartbeat timeout (bootstrap register GevHeartbeatTimeout),
    // written once the capture controls the camera, with heartbeats 4 times per
    // timeout. A capture that dies leaves the camera's control held for this
    // long, so it bounds how soon a restarted capture streams again. 0: the
    // camera's own (usually 3000 ms, with Aravis's 1 Hz heartbeats only).
    int heartbeat_timeout_ms = 1000;
    // An id that is not an IPv4 address is first looked for by GigE Vision
    // discovery (gige_discovery.h) for this long: found, it is opened by its
    // address. Not found: through Aravis's device list (USB3, anything else),
    // unless aravis_fallback is off (a reconnect to a camera known to be GigE).
    int discovery_timeout_ms = 1000;
    bool aravis_fallback = true;
};

struct CapturedFrame {
    const uint8_t* data = nullptr;
    size_t size_bytes = 0;
    int width_px = 0, height_px = 0;
    MonoFormat format = MonoFormat::kMono8;  // its pixel format
    bool format_known = true;                // false: a format the system does not take
    uint64_t frame_id = 0;
    int64_t device_ns = 0;   // camera time stamp
    int64_t arrival_ns = 0;  // host real time when popped
    bool complete = true;
    std::string status;  // Aravis buffer status when not complete
};

class AravisCamera {
public:
    // On failure, *held_elsewhere (if given) says whether the camera answered
    // but another application controls it: a capture that died keeps a GigE
    // camera's control until the camera's heartbeat timeout, so trying again
    // shortly is the remedy.
    static Result<std::unique_ptr<AravisCamera>> open(const CameraSettings& settings,
                                                      bool* held_elsewhere = nullptr);
    ~AravisCamera();

    Status start();
    void stop();

    enum class Pop { kFrame, kTimeout };
    // Waits up to timeout_ms for a frame. On kFrame, `frame` points into a
    // pool buffer that stays valid until release().
    Pop pop(int timeout_ms, CapturedFrame& frame);
    void release();

    Status set_exposure_us(double exposure_us);
    Status set_gain(double gain);
    double exposure_us() const { return exposure_us_; }
    int packet_size() const { return packet_size_; }  // GigE Vision stream packet size, 0 for USB3
    double gain() const { return gain_; }
    bool lost() const { return lost_.load(); }
    // The camera is gone (lost, or silent): the destructor then sends it
    // nothing (no AcquisitionStop), which would only wait out GVCP timeouts.
    void abandon();
    // "camera 'nir' (vendor model serial at address)"
    const std::string& description() const { return description_; }
    bool is_gige() const { return is_gige_; }
    // The camera's PtpStatus ("Slave": its clock follows the network's PTP master), "" without the feature.
    const std::string& ptp_status() const { return ptp_status_; }

    struct Statistics {
        uint64_t completed = 0, failures = 0, underruns = 0;
    };
    Statistics statistics() const;

    struct Impl;

private:
    AravisCamera() = default;
    std::unique_ptr<Impl> impl_;
    std::string description_;
    double exposure_us_ = 0, gain_ = 0;
    int packet_size_ = 0;
    bool is_gige_ = false;
    std::string ptp_status_;
    std::atomic<bool> lost_{false};
};

// Ids of the cameras Aravis can see now ("id at address"), for error messages.
std::vector<std::string> list_cameras();

}  // namespace nirtrack::capture
