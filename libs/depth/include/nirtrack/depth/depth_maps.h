// Image files of the depth service's tools (raw frames in: common/image_file.h):
// per-lens estimates out as maps over the raw image -- dense (each pixel interpolated from the three
// micro-image centres around it, so a smooth surface gives a smooth map, not
// a honeycomb), colour-mapped PNGs with a scale bar, and CSV. OpenCV stays in
// depth_maps.cpp. Plain library, no DDS.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/image_file.h"
#include "nirtrack/common/result.h"
#include "nirtrack/depth/virtual_depth.h"

namespace nirtrack::depth {

// Per-lens values interpolated over the raw image at `scale` (0.5: half size):
// inside the triangle of three neighbouring micro-image centres, the
// barycentric mix of those of them that are valid (NaN = invalid); a pixel
// is NaN if the lens nearest to it is invalid or off the grid.
struct LensMap {
    int width = 0, height = 0;
    double scale = 1;
    std::vector<float> value;  // row-major, NaN where unknown
    float at(int x, int y) const { return value[static_cast<size_t>(y) * width + x]; }
};
LensMap interpolate_lens_values(const MicroLensGrid& grid, const std::vector<float>& per_lens, double scale);

// Writes a map as a colour-mapped PNG (turbo; unknown pixels dark grey) with
// a scale bar labelled from lo to hi and a title. lo >= hi: the 2nd..98th
// percentile of the known values.
Status write_colour_map(const std::string& path, const LensMap& map, const std::string& title, double lo,
                        double hi);

// One line per lens: i, j, type, centre x, y (raw px), v, confidence, texture,
// neighbours used (v empty when invalid).
Status write_lens_csv(const std::string& path, const MicroLensGrid& grid,
                      const std::vector<LensDepth>& depth);

}  // namespace nirtrack::depth
