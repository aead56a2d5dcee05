// Image files of the depth service's tools: raw frames in (PGM, or PNG/TIFF/BMP
// through OpenCV, colour converted to grey), and per-lens estimates out as
// maps over the raw image -- dense (each pixel interpolated from the three
// micro-image centres around it, so a smooth surface gives a smooth map, not
// a honeycomb), colour-mapped PNGs with a scale bar, and CSV. OpenCV stays in
// depth_maps.cpp. Plain library, no DDS.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/pgm.h"
#include "nirtrack/common/result.h"
#include "virtual_depth.h"

namespace nirtrack::depth {

// A raw frame from a file: binary PGM (8 or 16 bit, as the bench writes), or
// any image OpenCV reads (PNG, TIFF, BMP, ...); colour images become grey
// (ITU-R BT.601 weights), 16-bit ones keep 16 bit. `note` says what was done.
Result<PgmImage> read_raw_image(const std::string& path, std::string* note = nullptr);

// Writes an 8-bit grey image as PGM, or PNG/TIFF/... through OpenCV, by the
// extension.
Status write_grey_image(const std::string& path, const PgmImage& image);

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
Status write_colour_map(const std::string& path, const LensMap& map, const std::string& title, double lo, double hi);

// One line per lens: i, j, type, centre x, y (raw px), v, confidence, texture,
// neighbours used (v empty when invalid).
Status write_lens_csv(const std::string& path, const MicroLensGrid& grid, const std::vector<LensDepth>& depth);

}  // namespace nirtrack::depth
