#include "nirtrack/console/console_api.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "nirtrack/common/clock.h"
#include "nirtrack/console/frame_encoder.h"
#include "nirtrack/console/web_assets.h"
#include "nirtrack/dds/message_json.h"

namespace nirtrack::console {

using dds::Json;

namespace {

constexpr size_t kMaxServices = 64;
constexpr size_t kCommandHistory = 20;

struct Sent {
    uint64_t id = 0;
    std::string kind;
    double u_px = 0, v_px = 0;
    uint32_t marker_id = 0;
    int64_t sent_ns = 0;
};

double age_s(int64_t then_ns, int64_t now_ns) {
    return static_cast<double>(now_ns - then_ns) * 1e-9;
}

uint64_t counter_value(const msg::ServiceStatus& s, std::string_view name) {
    for (const auto& c : s.counters()) {
        if (c.name().to_string() == name) return c.value();
    }
    return 0;
}

// "host" of a Host header value "host:port" or "[v6]:port".
std::string host_name(std::string_view host) {
    if (!host.empty() && host.front() == '[') {
        const size_t close = host.find(']');
        return std::string(host.substr(0, close == std::string_view::npos ? host.size() : close + 1));
    }
    return std::string(host.substr(0, host.find(':')));
}

}  // namespace

struct Console::Impl {
    ConsoleOptions options;
    CommandSink sink;
    mutable std::mutex mutex;
    // Latest samples, with the host time they arrived.
    // The latest frame, shared and never changed once stored: the encoder reads
    // it without copying its 2 MB again.
    std::shared_ptr<const msg::Image> image;
    int64_t image_received_ns = 0;
    std::optional<msg::MarkerArray> markers;
    int64_t markers_received_ns = 0;
    std::optional<msg::ToolPoseArray> tools;
    int64_t tools_received_ns = 0;
    std::map<std::string, std::pair<msg::ServiceStatus, int64_t>> services;
    std::map<std::string, std::pair<msg::CalibrationProgress, int64_t>> progress;
    std::deque<Sent> sent;
    uint64_t last_command_id = 0;
    ConsoleCounters counters;
    int64_t started_ns = realtime_ns();
    // The encoded image, one per frame, shared by every page.
    std::mutex encode_mutex;
    uint64_t jpeg_seq = 0;
    int64_t jpeg_stamp_ns = 0;
    bool jpeg_valid = false;
    std::string jpeg;
    int jpeg_width = 0, jpeg_height = 0;

    HttpResponse refuse(int status, const std::string& why, uint64_t ConsoleCounters::*counter) {
        std::lock_guard<std::mutex> lock(mutex);
        ++(counters.*counter);
        HttpResponse r = HttpResponse::error(status, why);
        if (status == 401) {
            // RFC 6750: a missing token is a bare challenge, a wrong one says so.
            r.headers.emplace_back("WWW-Authenticate",
                                   why == "wrong token"
                                       ? "Bearer realm=\"nirtrack-console\", error=\"invalid_token\""
                                       : "Bearer realm=\"nirtrack-console\"");
        }
        return r;
    }

    // The token check: nullopt when the request carries the console's token,
    // else the 401 (counted in `counter`).
    std::optional<HttpResponse> check_token(const HttpRequest& request, const char* what,
                                            uint64_t ConsoleCounters::*counter) {
        const std::string* auth = request.header("authorization");
        if (!auth) {
            return refuse(401,
                          std::string(what) +
                              " need 'Authorization: Bearer <token>' (the token is in the console's log)",
                          counter);
        }
        constexpr std::string_view kBearer = "Bearer ";
        if (auth->size() <= kBearer.size() || auth->compare(0, kBearer.size(), kBearer) != 0 ||
            !same_secret(std::string_view(*auth).substr(kBearer.size()), options.token)) {
            return refuse(401, "wrong token", counter);
        }
        return std::nullopt;
    }

    // The checks every command passes: the token, a JSON object body. Fills
    // `body`, or returns the refusal.
    std::optional<HttpResponse> authorize(const HttpRequest& request, Json& body) {
        if (auto refused = check_token(request, "commands", &ConsoleCounters::commands_unauthorized))
            return refused;
        const std::string* type = request.header("content-type");
        if (!type || type->rfind("application/json", 0) != 0) {
            return refuse(415, "send the command as Content-Type: application/json",
                          &ConsoleCounters::commands_invalid);
        }
        body = Json::parse(request.body, nullptr, false);
        if (body.is_discarded())
            return refuse(400, "the body is not JSON", &ConsoleCounters::commands_invalid);
        if (!body.is_object())
            return refuse(400, "the body must be a JSON object", &ConsoleCounters::commands_invalid);
        return std::nullopt;
    }

    // Ids grow with time, so a restarted console never reuses one a service
    // has seen (the tracker's status reports the last id it applied).
    uint64_t next_command_id() {
        std::lock_guard<std::mutex> lock(mutex);
        last_command_id =
            std::max<uint64_t>(last_command_id + 1, static_cast<uint64_t>(realtime_ns() / 1000));
        return last_command_id;
    }

    void remember(Sent sent) {
        std::lock_guard<std::mutex> lock(mutex);
        ++counters.commands_sent;
        this->sent.push_back(std::move(sent));
        while (this->sent.size() > kCommandHistory) this->sent.pop_front();
    }
};

Console::Console(ConsoleOptions options, CommandSink sink) : impl_(std::make_unique<Impl>()) {
    impl_->options = std::move(options);
    impl_->sink = std::move(sink);
}

Console::~Console() = default;

void Console::on_image(const msg::Image& image) {
    const int64_t now = realtime_ns();
    const double min_interval_ns = impl_->options.image_max_hz > 0 ? 1e9 / impl_->options.image_max_hz : 0;
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        if (impl_->image && static_cast<double>(now - impl_->image_received_ns) < min_interval_ns * 0.9)
            return;
    }
    auto copy = std::make_shared<const msg::Image>(image);  // the one copy, outside the lock
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->image = std::move(copy);
    impl_->image_received_ns = now;
}

void Console::on_markers(const msg::MarkerArray& markers) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->markers = markers;
    impl_->markers_received_ns = realtime_ns();
}

void Console::on_tools(const msg::ToolPoseArray& tools) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->tools = tools;
    impl_->tools_received_ns = realtime_ns();
}

void Console::on_status(const msg::ServiceStatus& status) {
    const int64_t now = realtime_ns();
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->services[status.instance().to_string()] = {status, now};
    // Keep the table bounded: instances that restarted under new names leave old rows.
    while (impl_->services.size() > kMaxServices) {
        auto oldest =
            std::min_element(impl_->services.begin(), impl_->services.end(),
                             [](const auto& a, const auto& b) { return a.second.second < b.second.second; });
        impl_->services.erase(oldest);
    }
}

void Console::on_progress(const msg::CalibrationProgress& progress) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->progress[progress.camera().to_string()] = {progress, realtime_ns()};
}

ConsoleCounters Console::counters() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->counters;
}

std::optional<HttpResponse> Console::check_host(const HttpRequest& request, bool command) {
    const std::string* host = request.header("host");
    const auto refuse = [&](int status, const std::string& why) {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        ++impl_->counters.wrong_host;
        return HttpResponse::error(status, why);
    };
    if (!impl_->options.allowed_hosts.empty()) {
        if (!host) return refuse(400, "no Host header");
        const std::string name = host_name(*host);
        const auto& allowed = impl_->options.allowed_hosts;
        if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
            // A page from another site that resolved its own name to this host
            // (DNS rebinding) must not reach the console.
            return refuse(421, "Host '" + name + "' is not a name of this console (console.allowed_hosts)");
        }
    }
    if (command) {
        // A command from a page of another origin is refused even with a token.
        const std::string* origin = request.header("origin");
        if (origin && (!host || *origin != "http://" + *host)) {
            return refuse(403, "cross-origin command refused (Origin " + *origin + ")");
        }
    }
    return std::nullopt;
}

HttpResponse Console::handle(const HttpRequest& request) {
    const bool read = request.method == "GET" || request.method == "HEAD";
    const bool is_command = request.path == "/api/command" || request.path == "/api/camera";
    if (auto refused = check_host(request, is_command && request.method == "POST")) return *refused;
    const auto only = [&](const char* allow) {
        HttpResponse r = HttpResponse::error(405, request.method + " is not allowed on " + request.path);
        r.headers.emplace_back("Allow", allow);
        return r;
    };
    if (is_command && request.method != "POST") return only("POST");
    if (request.path == "/api/command") return command(request);
    if (request.path == "/api/camera") return camera(request);
    const bool is_data = request.path == "/api/state" || request.path == "/api/image.jpg";
    if (is_data && !read) return only("GET, HEAD");
    if (is_data && impl_->options.reads_need_token) {
        if (auto refused =
                impl_->check_token(request, "state and images", &ConsoleCounters::reads_unauthorized)) {
            return *refused;
        }
    }
    if (request.path == "/api/state") return state_json();
    if (request.path == "/api/image.jpg") return image_jpeg();
    const std::string path = request.path == "/" ? "/index.html" : request.path;
    for (const WebAsset& a : web_assets()) {
        if (path == a.path) {
            if (!read) return only("GET, HEAD");
            HttpResponse r;
            r.content_type = a.content_type;
            r.body = std::string(a.body);
            return r;
        }
    }
    return HttpResponse::error(404, "no " + request.path + " here (try /, /api/state, /api/image.jpg)");
}

HttpResponse Console::state_json() {
    const int64_t now = realtime_ns();
    const dds::JsonOptions jo{0};
    std::lock_guard<std::mutex> lock(impl_->mutex);
    const Impl& s = *impl_;
    Json out = Json::object();
    out["console"] = {{"version", s.options.version},
                      {"host", s.options.host},
                      {"now_ns", now},
                      {"started_ns", s.started_ns},
                      {"image_topic", s.options.image_topic},
                      {"issuer", s.options.issuer},
                      {"status_stale_s", s.options.status_stale_s}};
    if (s.image) {
        const msg::Image& im = *s.image;
        out["image"] = {{"seq", im.header().seq()},
                        {"stamp_ns", im.header().stamp_ns()},
                        {"camera", im.camera().to_string()},
                        {"width_px", im.width_px()},
                        {"height_px", im.height_px()},
                        {"encoding", im.encoding().to_string()},
                        {"exposure_us", im.exposure_us()},
                        {"gain", im.gain()},
                        {"age_s", age_s(s.image_received_ns, now)}};
    } else {
        out["image"] = nullptr;
    }
    if (s.markers) {
        out["markers"] = dds::to_json(*s.markers, jo);
        out["markers"]["age_s"] = age_s(s.markers_received_ns, now);
    } else {
        out["markers"] = nullptr;
    }
    if (s.tools) {
        out["tools"] = dds::to_json(*s.tools, jo);
        out["tools"]["age_s"] = age_s(s.tools_received_ns, now);
    } else {
        out["tools"] = nullptr;
    }
    Json services = Json::array();
    const msg::ServiceStatus* tracker = nullptr;
    for (const auto& [instance, entry] : s.services) {
        Json j = dds::to_json(entry.first, jo);
        const double age = age_s(entry.second, now);
        j["age_s"] = age;
        j["stale"] = age > s.options.status_stale_s;
        services.push_back(std::move(j));
        if (entry.first.service().to_string() == "nirtrack-track" && age <= s.options.status_stale_s) {
            if (!tracker || counter_value(entry.first, "commands.last_id") >
                                counter_value(*tracker, "commands.last_id")) {
                tracker = &entry.first;
            }
        }
    }
    out["services"] = std::move(services);
    Json calibration = Json::array();
    for (const auto& [camera, entry] : s.progress) {
        Json j = dds::to_json(entry.first, jo);
        j["age_s"] = age_s(entry.second, now);
        calibration.push_back(std::move(j));
    }
    out["calibration"] = std::move(calibration);
    // What became of each command: the tracker's status carries the last
    // command id it applied, and its last error names a rejected one.
    const uint64_t applied = tracker ? counter_value(*tracker, "commands.last_id") : 0;
    const std::string tracker_error = tracker ? tracker->last_error().to_string() : std::string();
    Json commands = Json::array();
    for (const Sent& c : s.sent) {
        Json j = {{"command_id", c.id}, {"kind", c.kind}, {"sent_ns", c.sent_ns}};
        if (c.kind == "add") {
            j["u_px"] = c.u_px;
            j["v_px"] = c.v_px;
        }
        if (c.kind == "remove") j["marker_id"] = c.marker_id;
        const std::string tag = "command " + std::to_string(c.id) + " ";
        if (c.kind.rfind("camera", 0) == 0) {
            j["result"] = "sent";  // the capture service applies it; the frames' exposure and gain show it
        } else if (tracker_error.rfind(tag, 0) == 0) {
            j["result"] = "rejected";
            j["message"] = tracker_error;
        } else if (applied >= c.id) {
            j["result"] = "applied";
        } else {
            j["result"] = age_s(c.sent_ns, now) > 5.0 ? "no answer" : "sent";
        }
        commands.push_back(std::move(j));
    }
    out["commands"] = std::move(commands);
    HttpResponse r;
    // Strings from DDS may be cut inside a UTF-8 character (bounded strings): replaced, not a 500.
    r.body = out.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
    return r;
}

HttpResponse Console::image_jpeg() {
    // encode_mutex, then mutex: always in this order.
    std::lock_guard<std::mutex> enc(impl_->encode_mutex);
    std::shared_ptr<const msg::Image> frame;
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        if (!impl_->image)
            return HttpResponse::error(503, "no frame from " + impl_->options.image_topic + " yet");
        const msg::Image& latest = *impl_->image;
        // seq and stamp: a restarted camera counts from 0 again.
        if (!(impl_->jpeg_valid && impl_->jpeg_seq == latest.header().seq() &&
              impl_->jpeg_stamp_ns == latest.header().stamp_ns())) {
            frame = impl_->image;
        }
    }
    if (frame) {
        Result<std::string> jpeg =
            encode_jpeg(*frame, impl_->options.image_width_px, impl_->options.jpeg_quality);
        std::lock_guard<std::mutex> lock(impl_->mutex);
        if (!jpeg) {
            ++impl_->counters.frames_unusable;
            impl_->counters.last_frame_error =
                "frame " + std::to_string(frame->header().seq()) + ": " + jpeg.message();
            return HttpResponse::error(
                503, "the latest frame cannot be shown: " + impl_->counters.last_frame_error);
        }
        ++impl_->counters.images_encoded;
        impl_->jpeg = std::move(jpeg).value();
        impl_->jpeg_seq = frame->header().seq();
        impl_->jpeg_stamp_ns = frame->header().stamp_ns();
        impl_->jpeg_valid = true;
        impl_->jpeg_width = static_cast<int>(frame->width_px());
        impl_->jpeg_height = static_cast<int>(frame->height_px());
    }
    HttpResponse r;
    r.content_type = "image/jpeg";
    r.body = impl_->jpeg;
    r.headers.emplace_back("X-Frame-Seq", std::to_string(impl_->jpeg_seq));
    r.headers.emplace_back("X-Frame-Stamp-Ns", std::to_string(impl_->jpeg_stamp_ns));
    r.headers.emplace_back("X-Frame-Width", std::to_string(impl_->jpeg_width));
    r.headers.emplace_back("X-Frame-Height", std::to_string(impl_->jpeg_height));
    return r;
}

HttpResponse Console::command(const HttpRequest& request) {
    Impl& m = *impl_;
    const auto refuse = [&](int status, const std::string& why, uint64_t ConsoleCounters::*counter) {
        return m.refuse(status, why, counter);
    };
    Json body;
    if (auto refused = m.authorize(request, body)) return *refused;
    if (!body.contains("kind") || !body["kind"].is_string()) {
        return refuse(400, "'kind' (a string) is missing: add, remove, reset or auto_detect",
                      &ConsoleCounters::commands_invalid);
    }
    const std::string kind = body["kind"].get<std::string>();
    // The fields each kind takes; anything else is a mistake worth reporting.
    std::vector<std::string> allowed = {"kind"};
    if (kind == "add") allowed = {"kind", "u_px", "v_px"};
    if (kind == "remove") allowed = {"kind", "marker_id"};
    if (kind == "add" || kind == "remove" || kind == "reset" || kind == "auto_detect") {
        for (const auto& [key, value] : body.items()) {
            if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
                return refuse(400, "unknown field '" + key + "' for kind '" + kind + "'",
                              &ConsoleCounters::commands_invalid);
            }
        }
    }
    msg::TrackerCommand c;
    const auto number = [&](const char* key, double& value) -> std::optional<std::string> {
        if (!body.contains(key) || !body[key].is_number())
            return std::string("'") + key + "' (a number) is missing";
        value = body[key].get<double>();
        if (!std::isfinite(value)) return std::string("'") + key + "' is not finite";
        return std::nullopt;
    };
    if (kind == "add") {
        double u = 0, v = 0;
        if (auto e = number("u_px", u)) return refuse(400, *e, &ConsoleCounters::commands_invalid);
        if (auto e = number("v_px", v)) return refuse(400, *e, &ConsoleCounters::commands_invalid);
        uint32_t w = 0, h = 0;
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            if (impl_->image) {
                w = impl_->image->width_px();
                h = impl_->image->height_px();
            }
        }
        if (w == 0) {
            return refuse(409,
                          "no frame from " + impl_->options.image_topic + " yet: a pixel cannot be checked",
                          &ConsoleCounters::commands_invalid);
        }
        if (u < 0 || v < 0 || u >= w || v >= h) {
            char text[160];
            std::snprintf(text, sizeof text, "pixel (%.1f, %.1f) is outside the %ux%u NIR image", u, v, w, h);
            return refuse(422, text, &ConsoleCounters::commands_invalid);
        }
        c.kind(msg::TRACKER_ADD_AT_PIXEL);
        c.u_px(u);
        c.v_px(v);
    } else if (kind == "remove" || kind == "confirm") {
        if (!body.contains("marker_id") || !body["marker_id"].is_number_integer() ||
            body["marker_id"].get<int64_t>() < 0 || body["marker_id"].get<int64_t>() > 0xffffffffLL) {
            return refuse(400, "'marker_id' (a marker id, an integer >= 0) is missing",
                          &ConsoleCounters::commands_invalid);
        }
        c.kind(kind == "remove" ? msg::TRACKER_REMOVE : msg::TRACKER_CONFIRM);
        c.marker_id(static_cast<uint32_t>(body["marker_id"].get<int64_t>()));
    } else if (kind == "reset") {
        c.kind(msg::TRACKER_RESET);
    } else if (kind == "auto_detect") {
        c.kind(msg::TRACKER_AUTO_DETECT);
    } else {
        return refuse(400, "unknown kind '" + kind + "': add, remove, confirm, reset or auto_detect",
                      &ConsoleCounters::commands_invalid);
    }
    Sent sent;
    sent.id = m.next_command_id();
    c.command_id(sent.id);
    c.issuer(m.options.issuer);
    sent.kind = kind;
    sent.u_px = c.u_px();
    sent.v_px = c.v_px();
    sent.marker_id = c.marker_id();
    sent.sent_ns = realtime_ns();
    if (Status s = m.sink.tracker(c); !s) {
        return refuse(503, "the command could not be published: " + s.message(),
                      &ConsoleCounters::commands_failed);
    }
    m.remember(sent);
    HttpResponse r;
    r.status = 202;
    r.body = Json{{"command_id", sent.id}, {"kind", kind}, {"result", "sent"}}.dump() + "\n";
    return r;
}

HttpResponse Console::camera(const HttpRequest& request) {
    Impl& m = *impl_;
    const auto invalid = [&](const std::string& why) {
        return m.refuse(400, why, &ConsoleCounters::commands_invalid);
    };
    Json body;
    if (auto refused = m.authorize(request, body)) return *refused;
    for (const auto& [key, value] : body.items()) {
        if (key != "camera" && key != "exposure_us" && key != "gain" && key != "auto_exposure") {
            return invalid("unknown field '" + key + "' (camera, exposure_us, gain, auto_exposure)");
        }
    }
    if (!body.contains("camera") || !body["camera"].is_string())
        return invalid("'camera' (a camera name) is missing");
    const std::string name = body["camera"].get<std::string>();
    if (name.empty() || name.size() > 31 || !std::all_of(name.begin(), name.end(), [](char ch) {
            return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
        })) {
        return invalid("camera name '" + name.substr(0, 40) + "' is not 1-31 letters, digits, '_' or '-'");
    }
    msg::CameraControl c;
    c.camera(name);
    Sent sent;
    sent.kind = "camera " + name + ":";
    char text[64];
    // An optional number in [lo, hi]: absent (nullopt, no error), or its value, or the refusal.
    const auto in_range = [&](const char* key, double lo, double hi, const char* range,
                              std::optional<double>& value) -> std::optional<HttpResponse> {
        if (!body.contains(key)) return std::nullopt;
        const Json& v = body[key];
        if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi)) {
            return invalid(std::string("'") + key + "' must be a number in " + range);
        }
        value = v.get<double>();
        return std::nullopt;
    };
    std::optional<double> exposure, gain;
    if (auto r = in_range("exposure_us", 1.0, 1e7, "[1, 1e7]", exposure)) return *r;
    if (auto r = in_range("gain", 0.0, 1e4, "[0, 1e4]", gain)) return *r;
    if (exposure) {
        c.set_exposure(true);
        c.exposure_us(*exposure);
        std::snprintf(text, sizeof text, " exposure %.0f us", *exposure);
        sent.kind += text;
    }
    if (gain) {
        c.set_gain(true);
        c.gain(*gain);
        std::snprintf(text, sizeof text, " gain %g", *gain);
        sent.kind += text;
    }
    if (body.contains("auto_exposure")) {
        if (!body["auto_exposure"].is_boolean()) return invalid("'auto_exposure' must be true or false");
        c.set_auto_exposure(true);
        c.auto_exposure(body["auto_exposure"].get<bool>());
        sent.kind += c.auto_exposure() ? " auto exposure on" : " auto exposure off";
    }
    if (!c.set_exposure() && !c.set_gain() && !c.set_auto_exposure()) {
        return invalid("nothing to set: give exposure_us, gain or auto_exposure");
    }
    sent.id = m.next_command_id();
    c.command_id(sent.id);
    c.issuer(m.options.issuer);
    sent.sent_ns = realtime_ns();
    if (Status s = m.sink.camera(c); !s) {
        return m.refuse(503, "the command could not be published: " + s.message(),
                        &ConsoleCounters::commands_failed);
    }
    m.remember(sent);
    HttpResponse r;
    r.status = 202;
    r.body = Json{{"command_id", sent.id}, {"kind", "camera"}, {"result", "sent"}}.dump() + "\n";
    return r;
}

bool same_secret(std::string_view a, std::string_view b) {
    unsigned char diff = a.size() == b.size() ? 0 : 1;
    const size_t n = std::max(a.size(), b.size());
    for (size_t i = 0; i < n; ++i) {
        const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
        const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
        diff |= static_cast<unsigned char>(x ^ y);
    }
    return diff == 0;
}

Result<std::string> random_token() {
    std::ifstream in("/dev/urandom", std::ios::binary);
    unsigned char bytes[16];
    if (!in.read(reinterpret_cast<char*>(bytes), sizeof bytes)) {
        return Result<std::string>::error("cannot read /dev/urandom for the console token");
    }
    std::string hex;
    char two[3];
    for (unsigned char b : bytes) {
        std::snprintf(two, sizeof two, "%02x", b);
        hex += two;
    }
    return hex;
}

}  // namespace nirtrack::console
