#include "nirtrack/console/http.h"

#include <nlohmann/json.hpp>

namespace nirtrack::console {

namespace {

int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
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
        if (eq != std::string_view::npos && !percent_decode(pair.substr(eq + 1), value, true))
            return std::nullopt;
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

HttpResponse HttpResponse::error(int status, const std::string& message) {
    HttpResponse r;
    r.status = status;
    // Messages may quote request bytes that are not UTF-8: replaced, never an exception.
    r.body = nlohmann::json{{"error", message}, {"status", status}}.dump(
                 -1, ' ', false, nlohmann::json::error_handler_t::replace) +
             "\n";
    return r;
}

std::vector<std::pair<std::string, std::string>> response_headers(const HttpResponse& response) {
    std::vector<std::pair<std::string, std::string>> h = {
        {"Content-Type", response.content_type},
        {"Connection", "close"},
        {"Cache-Control", "no-store"},
        // The page loads only its own script, style and images; nothing may frame it.
        {"Content-Security-Policy", "default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'"},
        {"X-Content-Type-Options", "nosniff"},
        {"X-Frame-Options", "DENY"},
        {"Referrer-Policy", "no-referrer"},
    };
    h.insert(h.end(), response.headers.begin(), response.headers.end());
    return h;
}

}  // namespace nirtrack::console
