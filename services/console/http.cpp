#include "http.h"

#include <algorithm>
#include <cctype>

#include <nlohmann/json.hpp>

namespace nirtrack::console {

namespace {

constexpr size_t kMaxTarget = 2048;

bool is_token_char(char c) {
    // RFC 9110 tchar
    return std::isalnum(static_cast<unsigned char>(c)) || std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
    return s;
}

ParseResult fail(int status, std::string why) {
    ParseResult r;
    r.state = ParseState::kError;
    r.error_status = status;
    r.error = std::move(why);
    return r;
}

int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

// Finds the end of the header block: the index just past the empty line, or npos.
size_t header_end(std::string_view data) {
    for (size_t i = 0; i < data.size(); ++i) {
        if (data[i] != '\n') continue;
        if (i + 1 < data.size() && data[i + 1] == '\n') return i + 2;
        if (i + 2 < data.size() && data[i + 1] == '\r' && data[i + 2] == '\n') return i + 3;
    }
    return std::string_view::npos;
}

}  // namespace

const std::string* HttpRequest::header(std::string_view name) const {
    for (const auto& [k, v] : headers) {
        if (k == name) return &v;
    }
    return nullptr;
}

std::optional<std::string> HttpRequest::query(std::string_view key) const {
    std::string_view rest = query_string;
    while (!rest.empty()) {
        const size_t amp = rest.find('&');
        const std::string_view pair = rest.substr(0, amp);
        rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
        const size_t eq = pair.find('=');
        std::string name;
        if (!percent_decode(pair.substr(0, eq), name, true) || name != key) continue;
        std::string value;
        if (eq != std::string_view::npos && !percent_decode(pair.substr(eq + 1), value, true)) return std::nullopt;
        return value;
    }
    return std::nullopt;
}

bool percent_decode(std::string_view in, std::string& out, bool plus_is_space) {
    out.clear();
    out.reserve(in.size());
    for (size_t i = 0; i < in.size(); ++i) {
        char c = in[i];
        if (c == '%') {
            if (i + 2 >= in.size()) return false;  // two hex digits must follow
            const int hi = hex_value(in[i + 1]), lo = hex_value(in[i + 2]);
            if (hi < 0 || lo < 0) return false;
            c = static_cast<char>(hi * 16 + lo);
            if (c == '\0') return false;
            i += 2;
        } else if (c == '+' && plus_is_space) {
            c = ' ';
        }
        out.push_back(c);
    }
    return true;
}

ParseResult parse_request(std::string_view data, const ParseLimits& limits, HttpRequest& out) {
    // Leading empty lines before a request are allowed (RFC 9112 2.2).
    size_t start = 0;
    while (start < data.size() && (data[start] == '\r' || data[start] == '\n')) ++start;
    const std::string_view text = data.substr(start);
    const size_t end = header_end(text);
    if (end == std::string_view::npos) {
        if (text.size() > limits.max_header_bytes) {
            return fail(431, "request line and headers exceed " + std::to_string(limits.max_header_bytes) + " bytes");
        }
        return {};
    }
    if (end > limits.max_header_bytes) {
        return fail(431, "request line and headers exceed " + std::to_string(limits.max_header_bytes) + " bytes");
    }
    HttpRequest r;
    std::vector<std::string_view> lines;
    {
        std::string_view block = text.substr(0, end);
        while (!block.empty()) {
            const size_t nl = block.find('\n');
            std::string_view line = block.substr(0, nl);
            if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
            if (line.empty()) break;
            lines.push_back(line);
            block = block.substr(nl + 1);
        }
    }
    if (lines.empty()) return fail(400, "empty request");
    // Request line: METHOD SP target SP HTTP/x.y
    const std::string_view rl = lines[0];
    const size_t sp1 = rl.find(' ');
    const size_t sp2 = sp1 == std::string_view::npos ? sp1 : rl.find(' ', sp1 + 1);
    if (sp1 == std::string_view::npos || sp2 == std::string_view::npos || rl.find(' ', sp2 + 1) != std::string_view::npos) {
        return fail(400, "malformed request line (want 'METHOD /path HTTP/1.1')");
    }
    r.method = std::string(rl.substr(0, sp1));
    r.target = std::string(rl.substr(sp1 + 1, sp2 - sp1 - 1));
    r.version = std::string(rl.substr(sp2 + 1));
    if (r.method.empty() || r.method.size() > 16 || !std::all_of(r.method.begin(), r.method.end(), is_token_char)) {
        return fail(400, "malformed method in the request line");
    }
    if (r.version != "HTTP/1.1" && r.version != "HTTP/1.0") {
        if (r.version.rfind("HTTP/", 0) == 0) return fail(505, "HTTP version " + r.version + " is not supported (1.0, 1.1)");
        return fail(400, "malformed HTTP version in the request line");
    }
    if (r.target.size() > kMaxTarget) return fail(414, "request target longer than " + std::to_string(kMaxTarget) + " bytes");
    if (r.target.empty() || r.target[0] != '/') return fail(400, "request target must be a path starting with '/'");
    for (const char c : r.target) {
        if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f) return fail(400, "control character in the request target");
    }
    const size_t q = r.target.find('?');
    const std::string_view raw_path = std::string_view(r.target).substr(0, q);
    if (q != std::string::npos) r.query_string = r.target.substr(q + 1);
    if (const size_t hash = r.query_string.find('#'); hash != std::string::npos) r.query_string.resize(hash);
    if (!percent_decode(raw_path.substr(0, raw_path.find('#')), r.path)) return fail(400, "bad percent-escape in the path");
    // Headers
    if (lines.size() - 1 > limits.max_headers) {
        return fail(431, "more than " + std::to_string(limits.max_headers) + " header fields");
    }
    std::optional<size_t> content_length;
    for (size_t i = 1; i < lines.size(); ++i) {
        const std::string_view line = lines[i];
        if (line.front() == ' ' || line.front() == '\t') return fail(400, "folded header lines are not accepted");
        const size_t colon = line.find(':');
        if (colon == std::string_view::npos || colon == 0) return fail(400, "malformed header line " + std::to_string(i));
        const std::string_view name = line.substr(0, colon);
        if (!std::all_of(name.begin(), name.end(), is_token_char)) {
            return fail(400, "malformed header name on line " + std::to_string(i));
        }
        const std::string_view value = trim(line.substr(colon + 1));
        for (const char c : value) {
            if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f) {
                return fail(400, "control character in header '" + std::string(name) + "'");
            }
        }
        std::string key = lower(name);
        if (key == "transfer-encoding") {
            return fail(501, "Transfer-Encoding is not supported: send the body with Content-Length");
        }
        if (key == "content-length") {
            if (value.empty() || value.size() > 18 ||
                !std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; })) {
                return fail(400, "Content-Length '" + std::string(value) + "' is not a byte count");
            }
            const size_t n = std::stoull(std::string(value));
            if (content_length && *content_length != n) return fail(400, "two different Content-Length headers");
            content_length = n;
        }
        r.headers.emplace_back(std::move(key), std::string(value));
    }
    const size_t body_size = content_length.value_or(0);
    if (body_size > limits.max_body_bytes) {
        return fail(413, "body of " + std::to_string(body_size) + " bytes exceeds " +
                             std::to_string(limits.max_body_bytes));
    }
    if (text.size() - end < body_size) return {};  // the body is still coming
    r.body = std::string(text.substr(end, body_size));
    out = std::move(r);
    ParseResult done;
    done.state = ParseState::kComplete;
    done.consumed = start + end + body_size;
    return done;
}

const char* reason_phrase(int status) {
    switch (status) {
        case 200: return "OK";
        case 202: return "Accepted";
        case 204: return "No Content";
        case 304: return "Not Modified";
        case 400: return "Bad Request";
        case 401: return "Unauthorized";
        case 403: return "Forbidden";
        case 404: return "Not Found";
        case 405: return "Method Not Allowed";
        case 408: return "Request Timeout";
        case 411: return "Length Required";
        case 413: return "Content Too Large";
        case 414: return "URI Too Long";
        case 415: return "Unsupported Media Type";
        case 421: return "Misdirected Request";
        case 422: return "Unprocessable Content";
        case 429: return "Too Many Requests";
        case 431: return "Request Header Fields Too Large";
        case 500: return "Internal Server Error";
        case 501: return "Not Implemented";
        case 503: return "Service Unavailable";
        case 505: return "HTTP Version Not Supported";
        default: return "Unknown";
    }
}

HttpResponse HttpResponse::error(int status, const std::string& message) {
    HttpResponse r;
    r.status = status;
    // Messages may quote request bytes that are not UTF-8: replaced, never an exception.
    r.body = nlohmann::json{{"error", message}, {"status", status}}.dump(-1, ' ', false,
                                                                         nlohmann::json::error_handler_t::replace) +
             "\n";
    return r;
}

std::string serialize_response(const HttpResponse& response, bool head_only) {
    std::string out = "HTTP/1.1 " + std::to_string(response.status) + " " + reason_phrase(response.status) + "\r\n";
    out += "Content-Type: " + response.content_type + "\r\n";
    out += "Content-Length: " + std::to_string(response.body.size()) + "\r\n";
    out += "Connection: close\r\n";
    out += "Cache-Control: no-store\r\n";
    // The page loads only its own script, style and images; nothing may frame it.
    out += "Content-Security-Policy: default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'\r\n";
    out += "X-Content-Type-Options: nosniff\r\n";
    out += "X-Frame-Options: DENY\r\n";
    out += "Referrer-Policy: no-referrer\r\n";
    for (const auto& [k, v] : response.headers) out += k + ": " + v + "\r\n";
    out += "\r\n";
    if (!head_only) out += response.body;
    return out;
}

}  // namespace nirtrack::console
