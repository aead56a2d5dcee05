// The options of nirtrack-console, each declared beside its field.
// `nirtrack-console --print-config` prints them with their documentation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/common/version.h"
#include "nirtrack/console/console_api.h"
#include "nirtrack/console/http_server.h"

namespace nirtrack::console {

struct ConsoleConfig {
    HttpServerOptions http;
    ConsoleOptions console;
    std::string token_file;
    void declare(ConfigSchema& s) {
        s.add("console.port", &http.port, "TCP port of the page (0: any free port, printed at start)", 0,
              65535);
        s.add("console.bind", &http.bind,
              "IPv4 address to listen on: 127.0.0.1 (this host only, the default), 0.0.0.0 "
              "(every interface: put it behind a TLS proxy, see docs/console.md)");
        s.add("console.token", &console.token,
              "secret that commands must carry ('Authorization: Bearer TOKEN'); "
              "empty: a random one at each start, printed in the log");
        s.add("console.token_file", &token_file,
              "if set, the token is written to this file (mode 0600) at start, "
              "for scripts and the operator's launcher");
        s.add("console.allowed_hosts", &console.allowed_hosts,
              "Host header names the page may be reached by (the DNS-rebinding guard); empty: 127.0.0.1, "
              "localhost "
              "and [::1] when bound to 127.0.0.1, any when bound elsewhere");
        s.add("console.image_topic", &console.image_topic, "image topic shown live");
        s.add("console.image_width_px", &console.image_width_px,
              "the live image is scaled down to this width "
              "(0: full size)",
              0, 8192);
        s.add("console.jpeg_quality", &console.jpeg_quality, "JPEG quality of the live image", 1, 100);
        s.add("console.image_max_hz", &console.image_max_hz,
              "frames are kept for the page at most this often", 0.1, 100);
        s.add("console.status_stale_s", &console.status_stale_s,
              "a service without status for longer is shown stale", 0.5, 600);
        s.add("console.max_connections", &http.max_connections,
              "HTTP connections served at once (more get 503)", 1, 256);
        s.add("console.request_timeout_ms", &http.request_timeout_ms,
              "a request must arrive whole within this (else 408)", 100, 60000);
    }
};

}  // namespace nirtrack::console
