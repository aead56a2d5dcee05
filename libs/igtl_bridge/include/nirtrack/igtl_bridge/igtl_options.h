// The options of nirtrack-igtl, each declared beside its field.
// `nirtrack-igtl --print-config` prints them with their documentation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/igtl_bridge/igtl_messages.h"
#include "nirtrack/igtl_bridge/igtl_server.h"

namespace nirtrack::igtl_bridge {

struct IgtlConfig {
    ServerOptions server;
    BridgeOptions bridge;
    void declare(ConfigSchema& s) {
        s.add("igtl.port", &server.port,
              "TCP port OpenIGTLink receivers connect to (the protocol's default: 18944)", 1, 65535);
        s.add("igtl.bind", &server.bind,
              "IPv4 address to listen on: 127.0.0.1 (this host only, the default), 0.0.0.0 (every "
              "interface: receivers on other hosts), or one interface's address");
        s.add("igtl.send_timeout_ms", &server.send_timeout_ms,
              "a receiver that takes longer for one message is dropped", 1, 60000);
        s.add(
            "igtl.stall_timeout_ms", &server.stall_timeout_ms,
            "a client that begins a message (a partial header) and does not finish it within this is dropped",
            10, 600000);
        s.add("igtl.frame", &bridge.frame,
              "nir: positions in the NIR camera frame ('<Device>ToNIRCam'); base: in the "
              "tracker's base frame, e.g. '<Device>ToWorld' (markers without it: not sent)",
              {"nir", "base"});
        s.add("igtl.camera_reference", &bridge.camera_reference,
              "reference name of the NIR camera frame in device names");
        s.add("igtl.points_device", &bridge.points_device,
              "device name of the POINT message (all markers); empty: none");
        s.add("igtl.tools", &bridge.tools, "also a TRANSFORM per valid tool pose");
    }
};

}  // namespace nirtrack::igtl_bridge
