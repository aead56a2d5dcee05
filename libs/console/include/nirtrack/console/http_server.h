// The console's HTTP server: cpp-httplib (a maintained library, Debian's
// libcpp-httplib-dev) underneath, one thread per connection (at most
// HttpServerOptions::max_connections at once; more get 503), one request per
// connection (Connection: close). A request must arrive within
// request_timeout_ms, so a slow or silent client holds a thread for a bounded
// time. What httplib cannot parse is answered with its 4xx as a JSON error and
// counted; the handler sees every request that parsed, whatever its method
// and path, and an exception from it becomes a 500 -- the service never goes
// down on a request. No DDS; httplib.h is included by the .cpp only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/console/http.h"

namespace nirtrack::console {

struct HttpServerOptions {
    std::string bind = "127.0.0.1";
    int port = 8080;  // 0: any free port (see HttpServer::port())
    int max_connections = 16;
    int request_timeout_ms = 5000;
    int send_timeout_ms = 2000;
    size_t max_body_bytes = 64 * 1024;  // larger bodies: 413
};

struct HttpServerStats {
    uint64_t connections = 0;          // accepted
    uint64_t refused_connections = 0;  // over max_connections (answered 503)
    uint64_t requests = 0;             // parsed and handed to the handler
    uint64_t malformed = 0;            // refused by httplib's parser or ours (4xx), or timed out
    uint64_t responses_4xx = 0;        // all 4xx sent, the parser's and the handler's
    uint64_t responses_5xx = 0;
    uint64_t handler_exceptions = 0;
    int open = 0;  // connections being served now
};

using HttpHandler = std::function<HttpResponse(const HttpRequest&)>;

class HttpServer {
public:
    HttpServer();
    ~HttpServer();
    Status start(const HttpServerOptions& options, HttpHandler handler);
    void stop();       // waits for the connections being served
    int port() const;  // the port listened on
    HttpServerStats stats() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace nirtrack::console
