// Image files through OpenCV (imgcodecs), for the tools that take or write
// pictures: a raw frame from a PGM (as the bench writes it) or any image
// OpenCV reads (PNG, TIFF, BMP, ...; colour becomes grey), and grey images out.
// OpenCV stays in image_file.cpp.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/pgm.h"
#include "nirtrack/common/result.h"

namespace nirtrack {

// Binary PGM (8 or 16 bit), or an image OpenCV reads; colour images become
// grey (ITU-R BT.601 weights), 16-bit ones keep 16 bit. `note` says what was
// read ("964x670 colour, converted to grey, 8 bit"; "PGM").
Result<PgmImage> read_image_file(const std::string& path, std::string* note = nullptr);

// Writes an 8-bit grey image as PGM, or PNG/TIFF/... through OpenCV, by the
// extension.
Status write_grey_image(const std::string& path, const PgmImage& image);

// 8-bit copy of an image (16 bit: the high byte).
void to_mono8(const PgmImage& in, std::vector<uint8_t>& out);

}  // namespace nirtrack
