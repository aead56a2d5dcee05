// The console's HTTP requests and responses as its API sees them
// (console_api.h): plain data, no sockets and no DDS. The server that reads
// them off the network is cpp-httplib (http_server.h).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace nirtrack::console {

struct HttpRequest {
    std::string method;                                        // "GET"
    std::string target;                                        // "/api/state?x=1", as sent
    std::string path;                                          // "/api/state", percent-decoded
    std::string query_string;                                  // "x=1", raw
    std::string version;                                       // "HTTP/1.1"
    std::vector<std::pair<std::string, std::string>> headers;  // names lower-case, values trimmed
    std::string body;

    // The first header of this (lower-case) name, or nullptr.
    const std::string* header(std::string_view name) const;
    // A query parameter, percent- and '+'-decoded; nullopt if absent or badly encoded.
    std::optional<std::string> query(std::string_view key) const;
};

struct HttpResponse {
    int status = 200;
    std::string content_type = "application/json";
    std::string body;
    std::vector<std::pair<std::string, std::string>> headers;  // added to the defaults

    // {"error": message, "status": status} as JSON.
    static HttpResponse error(int status, const std::string& message);
};

// Decodes %XX escapes (and '+' as space if plus_is_space). False on a bad
// escape or a decoded NUL.
bool percent_decode(std::string_view in, std::string& out, bool plus_is_space = false);

// The headers of every console response: Content-Type, Connection: close, no
// caching and the security headers (a strict Content-Security-Policy, no
// framing, no sniffing, no referrer), then the response's own.
std::vector<std::pair<std::string, std::string>> response_headers(const HttpResponse& response);

}  // namespace nirtrack::console
