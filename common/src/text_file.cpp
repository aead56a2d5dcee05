#include "nirtrack/common/text_file.h"

#include <filesystem>
#include <fstream>

namespace nirtrack {

Status write_text_file(const std::string& path, const std::string& text) {
    const std::filesystem::path p(path);
    std::error_code ec;
    if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
    const std::string tmp = path + ".tmp";
    {
        std::ofstream out(tmp);
        out << text;
        if (!out) return Status::error("cannot write " + tmp);
    }
    std::filesystem::rename(tmp, path, ec);
    if (ec) return Status::error("cannot rename " + tmp + " to " + path + ": " + ec.message());
    return Status::ok();
}

}  // namespace nirtrack
