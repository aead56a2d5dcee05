// The console's live image: a NIR frame scaled down and JPEG-encoded
// (OpenCV, kept out of every other console file).
#pragma once

#include <string>

#include "nirtrack/common/result.h"
#include "nirtrack/msg/all.h"

namespace nirtrack::console {

// Scales `image` (mono8 or mono16; mono16 keeps its top 8 bits) to at most
// `max_width_px` wide (0: full size), keeping the aspect ratio, and encodes it
// as JPEG of `quality` (1..100). A frame whose size, step or data do not agree
// is an error that says which.
Result<std::string> encode_jpeg(const msg::Image& image, int max_width_px, int quality);

}  // namespace nirtrack::console
