// A small, strict HTTP/1.1 request parser and response writer for the
// operator console (nirtrack-console). No sockets here (http_server.h) and no
// DDS: plain functions, unit-tested and fuzzed on their own.
//
// What is accepted: one request per connection, GET/HEAD/POST/... with an
// origin-form target ("/path?query"), headers up to ParseLimits, and a body
// only with Content-Length. What is refused, with the status a client can act
// on: a request line or header that does not parse (400), a target longer than
// 2 KiB (414), headers over the limit (431), Transfer-Encoding (501: send
// Content-Length), a body over the limit (413), an HTTP version other than 1.0
// or 1.1 (505).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace nirtrack::console {

struct HttpRequest {
    std::string method;        // "GET"
    std::string target;        // "/api/state?x=1", as sent
    std::string path;          // "/api/state", percent-decoded
    std::string query_string;  // "x=1", raw
    std::string version;       // "HTTP/1.1"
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

struct ParseLimits {
    size_t max_header_bytes = 16 * 1024;  // request line and headers
    size_t max_body_bytes = 64 * 1024;
    size_t max_headers = 64;
};

enum class ParseState { kIncomplete, kComplete, kError };

struct ParseResult {
    ParseState state = ParseState::kIncomplete;
    size_t consumed = 0;    // bytes of `data` the complete request took
    int error_status = 0;   // kError: the HTTP status to answer with
    std::string error;      // kError: what was wrong, for the response and the log
};

// Parses the request at the start of `data` (bytes received so far). Until
// kComplete or kError, call again with more bytes.
ParseResult parse_request(std::string_view data, const ParseLimits& limits, HttpRequest& out);

// Decodes %XX escapes (and '+' as space if plus_is_space). False on a bad
// escape or a decoded NUL.
bool percent_decode(std::string_view in, std::string& out, bool plus_is_space = false);

// "OK", "Not Found", ...
const char* reason_phrase(int status);

// Status line, headers (Content-Type, Content-Length, Connection: close, no
// caching, and the security headers every console response carries), body
// unless head_only.
std::string serialize_response(const HttpResponse& response, bool head_only = false);

}  // namespace nirtrack::console
