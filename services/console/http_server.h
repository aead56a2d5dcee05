// The console's HTTP server: POSIX sockets, one thread per connection (at
// most HttpServerOptions::max_connections at once; more get 503), one request
// per connection (Connection: close). A request must arrive whole within
// request_timeout_ms (else 408), so a slow or silent client holds a thread for
// a bounded time. Requests the parser refuses are answered with its 4xx/5xx
// and counted; the handler sees only well-formed requests, and an exception
// from it becomes a 500 -- the service never goes down on a request. No DDS.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "http.h"
#include "nirtrack/common/result.h"

namespace nirtrack::console {

struct HttpServerOptions {
    std::string bind = "127.0.0.1";
    int port = 8080;  // 0: any free port (see HttpServer::port())
    int max_connections = 16;
    int request_timeout_ms = 5000;
    int send_timeout_ms = 2000;
    ParseLimits limits;
};

struct HttpServerStats {
    uint64_t connections = 0;          // accepted
    uint64_t refused_connections = 0;  // over max_connections (answered 503)
    uint64_t requests = 0;             // parsed and handed to the handler
    uint64_t malformed = 0;            // refused by the parser (4xx/5xx), timed out, or cut off
    uint64_t responses_4xx = 0;        // all 4xx sent, the parser's and the handler's
    uint64_t responses_5xx = 0;
    uint64_t handler_exceptions = 0;
    int open = 0;                      // connections being served now
};

using HttpHandler = std::function<HttpResponse(const HttpRequest&)>;

class HttpServer {
public:
    HttpServer();
    ~HttpServer();
    Status start(const HttpServerOptions& options, HttpHandler handler);
    void stop();  // waits for the connections being served
    int port() const;  // the port listened on
    HttpServerStats stats() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace nirtrack::console
