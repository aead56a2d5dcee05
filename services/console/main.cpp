// nirtrack-console: the web operator console. Serves a page on loopback (by
// default) with the live NIR image, the tracker's markers over it, their 3D
// positions, the status of every service and calibration progress; clicks and
// buttons on the page become tracker commands (tracking/commands), which need
// the console's token. docs/console.md.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/common/version.h"
#include "nirtrack/console/console_api.h"
#include "nirtrack/console/console_options.h"
#include "nirtrack/console/http_server.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::console;

namespace {

ConsoleConfig g_config;

std::string hostname() {
    char name[256] = {0};
    if (::gethostname(name, sizeof name - 1) != 0) return "?";
    return name;
}

// Written to a temporary file created 0600 (never readable by others, not even
// briefly) and renamed into place.
Status write_token(const std::string& path, const std::string& token) {
    const std::string tmp = path + ".tmp";
    ::unlink(tmp.c_str());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0)
        return Status::error("console.token_file: cannot create " + tmp + ": " + std::strerror(errno));
    const std::string line = token + "\n";
    const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
    ::close(fd);
    if (!written || std::rename(tmp.c_str(), path.c_str()) != 0) {
        ::unlink(tmp.c_str());
        return Status::error("console.token_file: cannot write " + path + ": " + std::strerror(errno));
    }
    return Status::ok();
}

int run(ServiceContext& ctx) {
    ConsoleConfig c = g_config;
    if (c.console.token.empty()) {
        Result<std::string> t = random_token();
        if (!t) return log_error(t.message()), 1;
        c.console.token = *t;
    }
    if (!c.token_file.empty()) {
        if (Status s = write_token(c.token_file, c.console.token); !s) return log_error(s.message()), 1;
    }
    const bool loopback = c.http.bind.rfind("127.", 0) == 0;
    if (c.console.allowed_hosts.empty() && loopback) {
        c.console.allowed_hosts = {"127.0.0.1", "localhost", "[::1]", c.http.bind};
    }
    // Beyond this host, the markers and the live image need the token as commands do.
    c.console.reads_need_token = !loopback;
    c.console.version = NIRTRACK_VERSION;
    c.console.host = hostname();
    c.console.issuer = "console@" + c.console.host;

    auto commands =
        Writer<msg::TrackerCommand>::create(ctx.participant, "tracking/commands", QosClass::kCommand);
    auto controls = Writer<msg::CameraControl>::create(ctx.participant, "camera/control", QosClass::kCommand);
    if (!commands || !controls) return log_error(!commands ? commands.message() : controls.message()), 1;
    CommandSink sink;
    sink.tracker = [&](msg::TrackerCommand& cmd) {
        if (!(*commands)->write(cmd)) return Status::error("DDS refused the sample on tracking/commands");
        const char* kinds[] = {"add", "remove", "reset", "auto-detect"};
        std::string what = kinds[std::min<int>(static_cast<int>(cmd.kind()), 3)];
        if (cmd.kind() == msg::TRACKER_ADD_AT_PIXEL) {
            what += " at (" + std::to_string(cmd.u_px()) + ", " + std::to_string(cmd.v_px()) + ")";
        } else if (cmd.kind() == msg::TRACKER_REMOVE) {
            what += " marker " + std::to_string(cmd.marker_id());
        }
        log_info("command " + std::to_string(cmd.command_id()) + " sent: " + what);
        return Status::ok();
    };
    sink.camera = [&](msg::CameraControl& cmd) {
        if (!(*controls)->write(cmd)) return Status::error("DDS refused the sample on camera/control");
        log_info("camera command " + std::to_string(cmd.command_id()) + " sent to '" +
                 cmd.camera().to_string() + "'");
        return Status::ok();
    };
    Console console(c.console, sink);

    std::vector<std::unique_ptr<ReaderBase>> readers;
    auto keep = [&](auto result) -> bool {
        if (!result) {
            log_error(result.message());
            ctx.status.report_error(result.message(), msg::SERVICE_ERROR);
            return false;
        }
        readers.push_back(std::move(*result));
        return true;
    };
    // The image reader is best effort: a slow page never slows the camera stream.
    if (!keep(Reader<msg::Image>::create(
            ctx.participant, c.console.image_topic, QosClass::kStreamBestEffort,
            [&](const msg::Image& m, const SampleMeta&) { console.on_image(m); })) ||
        !keep(Reader<msg::MarkerArray>::create(
            ctx.participant, "tracking/markers", QosClass::kTelemetry,
            [&](const msg::MarkerArray& m, const SampleMeta&) { console.on_markers(m); })) ||
        !keep(Reader<msg::ToolPoseArray>::create(
            ctx.participant, "tracking/tools", QosClass::kTelemetry,
            [&](const msg::ToolPoseArray& m, const SampleMeta&) { console.on_tools(m); })) ||
        !keep(Reader<msg::ServiceStatus>::create(
            ctx.participant, "system/status", QosClass::kStatus,
            [&](const msg::ServiceStatus& m, const SampleMeta&) { console.on_status(m); })) ||
        !keep(Reader<msg::CalibrationProgress>::create(
            ctx.participant, "calibration/progress", QosClass::kStatus,
            [&](const msg::CalibrationProgress& m, const SampleMeta&) { console.on_progress(m); }))) {
        return 1;
    }

    HttpServer server;
    if (Status s = server.start(c.http, [&](const HttpRequest& r) { return console.handle(r); }); !s) {
        log_error(s.message());
        ctx.status.report_error(s.message(), msg::SERVICE_ERROR);
        return 1;
    }
    const std::string url = "http://" + (c.http.bind == "0.0.0.0" ? std::string("127.0.0.1") : c.http.bind) +
                            ":" + std::to_string(server.port()) + "/";
    log_info(
        "console on " + url + " (image " + c.console.image_topic + ")" +
        (c.console.reads_need_token ? "; bound beyond loopback: state and images need the token too" : ""));
    if (c.token_file.empty()) {
        log_info("operator page with the command token: " + url + "#token=" + c.console.token);
    } else {  // the secret stays in its 0600 file, out of logs other users may read
        log_info("operator page: " + url + "#token=<the token in " + c.token_file + ">");
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    uint64_t unusable = 0, refused = 0;
    while (!wait_for_stop(std::chrono::milliseconds(500))) {
        const HttpServerStats h = server.stats();
        const ConsoleCounters k = console.counters();
        ctx.status.set_count("http.connections", h.connections);
        ctx.status.set_count("http.open", static_cast<uint64_t>(h.open));
        ctx.status.set_count("http.requests", h.requests);
        ctx.status.set_count("http.malformed", h.malformed);
        ctx.status.set_count("http.refused_connections", h.refused_connections);
        ctx.status.set_count("http.responses_4xx", h.responses_4xx);
        ctx.status.set_count("http.responses_5xx", h.responses_5xx);
        ctx.status.set_count("http.handler_exceptions", h.handler_exceptions);
        ctx.status.set_count("commands.sent", k.commands_sent);
        ctx.status.set_count("commands.unauthorized", k.commands_unauthorized);
        ctx.status.set_count("reads.unauthorized", k.reads_unauthorized);
        ctx.status.set_count("commands.invalid", k.commands_invalid);
        ctx.status.set_count("commands.failed", k.commands_failed);
        ctx.status.set_count("http.wrong_host", k.wrong_host);
        ctx.status.set_count("images.encoded", k.images_encoded);
        ctx.status.set_count("images.unusable", k.frames_unusable);
        if (k.frames_unusable > unusable) {
            log_warn("unusable frame(s) on " + c.console.image_topic + ": " + k.last_frame_error);
            ctx.status.report_error(k.last_frame_error, msg::SERVICE_RUNNING);
            unusable = k.frames_unusable;
        }
        if (k.commands_unauthorized > refused) {
            log_warn(std::to_string(k.commands_unauthorized - refused) +
                     " command(s) without a valid token refused");
            refused = k.commands_unauthorized;
        }
    }
    server.stop();
    readers.clear();
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-console";
    def.summary =
        "The web operator console: a page (http://127.0.0.1:8080/ by default) with the live NIR image and "
        "the\n"
        "tracker's markers over it, their 3D positions, every service's status and calibration progress. "
        "Click\n"
        "on a marker in the image to start tracking it; remove, reset and auto-detect from the page. "
        "Commands\n"
        "need the console's token (printed at start: open the printed URL). See docs/console.md.";
    def.declare = [](ConfigSchema& s) { g_config.declare(s); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--port", "console.port", &a, "PORT", "TCP port (default 8080; 0: any free port)");
        args.alias_for_key("--bind", "console.bind", &a, "ADDRESS",
                           "IPv4 address to listen on (default 127.0.0.1)");
        args.alias_for_key("--token", "console.token", &a, "TOKEN",
                           "command token (default: random, printed)");
        args.alias_for_key("--token-file", "console.token_file", &a, "FILE",
                           "write the token to FILE (mode 0600)");
    };
    def.run = run;
    return run_service(argc, argv, def);
}
