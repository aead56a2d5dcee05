// Writing a text file atomically: a temporary file beside it, then a rename,
// so readers never see half a file. Creates the parent folders.
#pragma once

#include <string>

#include "nirtrack/common/result.h"

namespace nirtrack {

Status write_text_file(const std::string& path, const std::string& text);

}  // namespace nirtrack
