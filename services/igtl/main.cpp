// nirtrack-igtl: the OpenIGTLink bridge. Subscribes to tracking/markers and
// tracking/tools and serves them to OpenIGTLink receivers (3D Slicer's
// OpenIGTLinkIF, PLUS) as TRANSFORM messages per marker and tool and a POINT
// list (igtl_messages.h), on TCP port 18944 by default. docs/igtl.md.
#include <chrono>
#include <thread>

#include "nirtrack/common/clock.h"
#include "nirtrack/common/log.h"
#include "nirtrack/common/signals.h"
#include "nirtrack/dds/endpoint.h"
#include "nirtrack/dds/service.h"
#include "nirtrack/igtl_bridge/igtl_messages.h"
#include "nirtrack/igtl_bridge/igtl_options.h"
#include "nirtrack/igtl_bridge/igtl_server.h"

using namespace nirtrack;
using namespace nirtrack::dds;
using namespace nirtrack::igtl_bridge;

namespace {

IgtlConfig g_config;

int run(ServiceContext& ctx) {
    const IgtlConfig& c = g_config;
    Server server;
    if (Status s = server.start(c.server); !s) {
        log_error(s.message());
        ctx.status.report_error(s.message(), msg::SERVICE_ERROR);
        return 1;
    }
    log_info("serving OpenIGTLink on " + c.server.bind + ":" + std::to_string(c.server.port) + " (frame " +
             c.bridge.frame + ")");
    const auto send = [&](std::vector<Encoded>&& encoded, int64_t stamp_ns) {
        if (encoded.empty()) return;
        std::vector<std::string> bytes;
        bytes.reserve(encoded.size());
        for (Encoded& e : encoded) bytes.push_back(std::move(e.bytes));  // the packed messages, not copied
        server.broadcast(bytes);
        ctx.status.record_latency_ns(realtime_ns() - stamp_ns);
    };
    auto markers =
        Reader<msg::MarkerArray>::create(ctx.participant, "tracking/markers", QosClass::kTelemetry,
                                         [&](const msg::MarkerArray& a, const SampleMeta&) {
                                             send(encode_markers(a, c.bridge), a.header().stamp_ns());
                                         });
    auto tools =
        Reader<msg::ToolPoseArray>::create(ctx.participant, "tracking/tools", QosClass::kTelemetry,
                                           [&](const msg::ToolPoseArray& a, const SampleMeta&) {
                                               send(encode_tools(a, c.bridge), a.header().stamp_ns());
                                           });
    if (!markers || !tools) {
        const std::string m = !markers ? markers.status().message() : tools.status().message();
        log_error(m);
        ctx.status.report_error(m, msg::SERVICE_ERROR);
        return 1;
    }
    ctx.status.set_state(msg::SERVICE_RUNNING);
    size_t clients = 0;
    while (!stop_requested()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        const ServerStats st = server.stats();
        ctx.status.set_count("igtl.clients", st.clients);
        ctx.status.set_count("igtl.accepted", st.accepted);
        ctx.status.set_count("igtl.dropped", st.dropped);
        ctx.status.set_count("igtl.messages_sent", st.messages_sent);
        ctx.status.set_count("igtl.send_failures", st.send_failures);
        ctx.status.set_count("igtl.client_messages", st.client_messages);
        ctx.status.set_count("igtl.bad_client_messages", st.bad_client_messages);
        ctx.status.set_count("igtl.stalled_clients", st.stalled_clients);
        if (st.clients != clients) log_info(std::to_string(st.clients) + " OpenIGTLink client(s) connected");
        clients = st.clients;
    }
    markers.value().reset();
    tools.value().reset();
    server.stop();
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    ServiceDefinition def;
    def.name = "nirtrack-igtl";
    def.summary =
        "The OpenIGTLink bridge: serves tracking/markers and tracking/tools to 3D Slicer (OpenIGTLinkIF), "
        "PLUS and\n"
        "any OpenIGTLink v2 receiver: a TRANSFORM per marker measured in 3D ('Marker<id>ToNIRCam', identity\n"
        "rotation, the position in mm), a TRANSFORM per valid tool pose ('<Tool>ToNIRCam') and a POINT list\n"
        "('NIRMarkers'), stamped with the NIR exposure time. TCP port 18944 by default. See docs/igtl.md.";
    def.declare = [](ConfigSchema& s) { g_config.declare(s); };
    def.add_arguments = [](ArgParser& args, std::vector<std::string>& a) {
        args.alias_for_key("--port", "igtl.port", &a, "PORT", "TCP port (default 18944)");
        args.alias_for_key("--frame", "igtl.frame", &a, "FRAME", "nir or base");
        args.alias_for_key("--bind", "igtl.bind", &a, "ADDRESS",
                           "IPv4 address to listen on (default 127.0.0.1)");
    };
    def.run = run;
    return run_service(argc, argv, def);
}
