// The page's files (web/), compiled into the binary by embed_web.cmake so
// that nirtrack-console is one file to deploy.
#pragma once

#include <string_view>
#include <vector>

namespace nirtrack::console {

struct WebAsset {
    const char* path;          // "/index.html"
    const char* content_type;  // "text/html; charset=utf-8"
    std::string_view body;
};

const std::vector<WebAsset>& web_assets();

}  // namespace nirtrack::console
