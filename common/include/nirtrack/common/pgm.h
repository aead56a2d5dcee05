// Binary PGM (P5) files, 8 or 16 bit: how raw frames are stored as files
// (the bench's raw snapshot, nirtrack-depth export). 16-bit samples are
// big-endian in the file (Netpbm) and native in memory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack {

struct PgmImage {
    int width = 0, height = 0;
    int bytes_per_pixel = 1;    // 1 (maxval <= 255) or 2
    std::vector<uint8_t> data;  // width * height * bytes_per_pixel, rows packed
};

// Errors say what is wrong and where (not P5, bad header, truncated data).
Result<PgmImage> read_pgm(const std::string& path);
Status write_pgm(const std::string& path, const PgmImage& image);

}  // namespace nirtrack
