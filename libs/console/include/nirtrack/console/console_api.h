// The operator console's state and HTTP API, without sockets or DDS: the
// service main feeds it the samples its DDS readers get (on_*), the HTTP
// server hands it requests (handle), and it publishes tracker commands
// through the CommandSink it was given. docs/console.md describes the API.
//
//   GET  /                 the page (web/index.html, console.js, console.css)
//   GET  /api/state        JSON: image meta, markers, tools, services, calibration progress, commands
//   GET  /api/image.jpg    the latest NIR frame, scaled down (JPEG; X-Frame-* headers)
//   POST /api/command      {"kind": "add", "u_px": .., "v_px": ..} | {"kind": "remove", "marker_id": N}
//                          | {"kind": "reset"} | {"kind": "auto_detect"}; needs "Authorization: Bearer
//                          TOKEN"; an add is checked against the size of the latest frame (409 before the
//                          first)
//   POST /api/camera       {"camera": "nir", "exposure_us": .., "gain": .., "auto_exposure": true|false}
//                          (any of the three settings) -> camera/control; needs the token too
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nirtrack/common/result.h"
#include "nirtrack/console/http.h"
#include "nirtrack/msg/all.h"

namespace nirtrack::console {

struct ConsoleOptions {
    std::string token;                       // commands need "Authorization: Bearer <token>"; never empty
    std::vector<std::string> allowed_hosts;  // Host header names accepted (DNS-rebinding guard); empty: any
    // /api/state and /api/image.jpg need the token too (the page and its
    // script do not: they hold nothing). On whenever the console is bound
    // beyond loopback: the markers and the live image are patient data.
    bool reads_need_token = false;
    int image_width_px = 1024;  // the live image is scaled to at most this width (0: full size)
    int jpeg_quality = 80;
    double image_max_hz = 10.0;      // frames kept for the page at most this often
    double status_stale_s = 3.0;     // a service without status for longer is shown stale
    std::string issuer = "console";  // TrackerCommand.issuer
    std::string version;
    std::string host;
    std::string image_topic = "nir/image";
};

// Commands the page sends go out through these (the service main publishes
// them on tracking/commands and camera/control). An error is answered with 503.
struct CommandSink {
    std::function<Status(msg::TrackerCommand&)> tracker;
    std::function<Status(msg::CameraControl&)> camera;
};

struct ConsoleCounters {
    uint64_t commands_sent = 0;
    uint64_t commands_unauthorized = 0;  // missing or wrong token
    uint64_t reads_unauthorized = 0;     // state or image without the token, where reads need it
    uint64_t commands_invalid = 0;       // body or fields refused
    uint64_t commands_failed = 0;        // the sink (DDS) refused
    uint64_t wrong_host = 0;             // Host or Origin refused
    uint64_t images_encoded = 0;
    uint64_t frames_unusable = 0;  // frames the encoder refused (size, step, encoding)
    std::string last_frame_error;
};

class Console {
public:
    Console(ConsoleOptions options, CommandSink sink);
    ~Console();

    // Samples from DDS (any thread).
    void on_image(const msg::Image& image);
    void on_markers(const msg::MarkerArray& markers);
    void on_tools(const msg::ToolPoseArray& tools);
    void on_status(const msg::ServiceStatus& status);
    void on_progress(const msg::CalibrationProgress& progress);

    // One HTTP request (any thread).
    HttpResponse handle(const HttpRequest& request);

    ConsoleCounters counters() const;

private:
    HttpResponse state_json();
    HttpResponse image_jpeg();
    HttpResponse command(const HttpRequest& request);
    HttpResponse camera(const HttpRequest& request);
    std::optional<HttpResponse> check_host(const HttpRequest& request, bool command);

    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Constant-time comparison (the token check must not leak how much matched).
bool same_secret(std::string_view a, std::string_view b);

// A random 128-bit token, as 32 hex digits (from /dev/urandom).
Result<std::string> random_token();

}  // namespace nirtrack::console
