// The options of nirtrack-capture, each declared beside its field.
// `nirtrack-capture --print-config` prints them with their documentation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/capture/aravis_camera.h"
#include "nirtrack/capture/auto_exposure.h"
#include "nirtrack/capture/frame_timing.h"
#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"

namespace nirtrack::capture {

struct CaptureOptions {
    CameraSettings camera;
    std::string topic = "nir/image";
    std::string frame_id;  // default: camera.name
    std::string timestamp_clock = "auto";
    std::string timestamp_reference = "exposure_middle";
    double transfer_latency_us = 0.0;
    double link_mbit_s = 1000.0;
    int retry_interval_ms = 250;
    int frame_timeout_ms = 1000;
    bool wait_for_camera_at_start = false;
    int control_wait_ms = 6000;
    bool auto_exposure_enabled = false;
    std::string marker_topic = "tracking/markers";
    AutoExposure::Options auto_options;
    int debug_processing_delay_ms = 0;  // tests only: slow the loop to provoke dropped frames

    void declare(ConfigSchema& s) {
        s.add("camera.id", &camera.id, "Aravis device id, serial number or IP address of the camera");
        s.add("camera.name", &camera.name, "our name for the camera (Image.camera, CameraControl key)");
        s.add("camera.topic", &topic, "topic to publish frames on (nir/image, plenoptic/raw)");
        s.add("camera.frame_id", &frame_id, "header.frame_id of the frames (default: camera.name)");
        s.add("camera.pixel_format", &camera.pixel_format,
              "pixel format; the 12-bit ones are published as mono16 with the value in the top bits",
              {"Mono8", "Mono12", "Mono12Packed", "Mono12p", "Mono16"});
        s.add("camera.offset_x_px", &camera.offset_x_px, "region left edge, px", 0, 65535);
        s.add("camera.offset_y_px", &camera.offset_y_px, "region top edge, px", 0, 65535);
        s.add("camera.width_px", &camera.width_px, "region width, px (0: full sensor)", 0, 65535);
        s.add("camera.height_px", &camera.height_px, "region height, px (0: full sensor)", 0, 65535);
        s.add("camera.exposure_us", &camera.exposure_us,
              "exposure time, us (paper: 50,000); camera: keep the camera's current exposure", 1.0, 1e7,
              "camera");
        s.add("camera.gain", &camera.gain,
              "gain, camera units (paper: 40); camera: keep the camera's current gain", 0.0, 1e4, "camera");
        s.add("camera.frame_rate_hz", &camera.frame_rate_hz, "frame rate when free running, Hz (0: camera's)",
              0.0, 1000.0);
        s.add("camera.trigger_mode", &camera.trigger_mode, "off: free running; on: frames on triggers",
              {"off", "on"});
        s.add("camera.trigger_source", &camera.trigger_source,
              "trigger source when trigger_mode is on (Line0, Software, ...)");
        s.add("camera.buffer_count", &camera.buffer_count, "pre-allocated frame buffers", 2, 256);
        s.add("camera.packet_size", &camera.packet_size, "GigE packet size, bytes (0: negotiate)", 0, 65536);
        s.add("camera.heartbeat_timeout_ms", &camera.heartbeat_timeout_ms,
              "GigE: the camera's heartbeat timeout, ms, with heartbeats 4 times per timeout; a capture that "
              "dies "
              "holds the camera this long, so it bounds a restart (0: the camera's own, usually 3000)",
              0, 600000);
        s.add("timestamp.clock", &timestamp_clock,
              "host_clock: the camera's stamps are host time (PTP); estimate_offset: map the camera's own "
              "clock from the frames' arrival; auto: host_clock when the camera's PtpStatus is Slave, "
              "else estimate_offset",
              {"auto", "host_clock", "estimate_offset"});
        s.add("timestamp.reference", &timestamp_reference, "what the camera's stamp marks",
              {"exposure_start", "exposure_middle", "exposure_end"});
        s.add("timestamp.transfer_latency_us", &transfer_latency_us,
              "estimate_offset: fixed delay from a frame's last packet on the link to its arrival here, us",
              0.0, 1e6);
        s.add(
            "timestamp.link_mbit_s", &link_mbit_s,
            "estimate_offset: the camera link's rate; a frame arrives no sooner than its payload crosses it "
            "(GigE Vision packets), Mbit/s (0: not counted)",
            0.0, 1e5);
        s.add("reconnect.retry_interval_ms", &retry_interval_ms, "time between reconnection attempts, ms", 10,
              60000);
        s.add("reconnect.frame_timeout_ms", &frame_timeout_ms, "no frame for this long = camera lost, ms",
              100, 600000);
        s.add("reconnect.control_wait_ms", &control_wait_ms,
              "at start, how long to keep trying a camera that another application controls (a capture that "
              "died "
              "holds it until the camera's heartbeat timeout, camera.heartbeat_timeout_ms) before giving up, "
              "ms",
              0, 600000);
        s.add("reconnect.wait_for_camera_at_start", &wait_for_camera_at_start,
              "retry when the camera is missing at start instead of exiting");
        s.add("auto_exposure.enabled", &auto_exposure_enabled,
              "keep the brightest tracked marker's peak in the band");
        s.add("auto_exposure.marker_topic", &marker_topic, "marker topic with intensity statistics");
        s.add("auto_exposure.target_min_dn", &auto_options.target_min_dn, "band low end, DN", 1.0, 255.0);
        s.add("auto_exposure.target_max_dn", &auto_options.target_max_dn, "band high end, DN", 1.0, 255.0);
        s.add("auto_exposure.min_exposure_us", &auto_options.min_exposure_us,
              "lowest exposure it may set, us", 1.0, 1e7);
        s.add("auto_exposure.max_exposure_us", &auto_options.max_exposure_us,
              "highest exposure it may set, us", 1.0, 1e7);
        s.add("auto_exposure.max_step", &auto_options.max_step, "largest change per step (factor)", 1.01,
              10.0);
        s.add("auto_exposure.interval_frames", &auto_options.interval_frames, "frames between changes", 1,
              1000);
        s.add("debug.processing_delay_ms", &debug_processing_delay_ms,
              "tests only: extra delay per frame to provoke drops", 0, 10000);
    }
    Status validate() {
        if (camera.id.empty())
            return Status::error("camera.id is required (an Aravis id, serial number or address)");
        if (camera.heartbeat_timeout_ms > 0 && camera.heartbeat_timeout_ms < 500) {
            return Status::error("camera.heartbeat_timeout_ms " +
                                 std::to_string(camera.heartbeat_timeout_ms) +
                                 " is below the 500 ms that GigE Vision allows (0: the camera's own)");
        }
        if (frame_id.empty()) frame_id = camera.name;
        if (auto_exposure_enabled) {
            const std::string e = auto_options.validate();
            if (!e.empty()) return Status::error("auto_exposure: " + e);
        }
        return Status::ok();
    }
};

}  // namespace nirtrack::capture
