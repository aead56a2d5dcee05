#include "nirtrack/common/image_file.h"

#include <algorithm>
#include <cctype>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nirtrack/common/pixels.h"

namespace nirtrack {

namespace {
bool ends_with_ci(std::string s, std::string suffix) {
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

Result<PgmImage> read_image_file(const std::string& path, std::string* note) {
    if (ends_with_ci(path, ".pgm")) {
        if (note) *note = "PGM";
        return read_pgm(path);
    }
    cv::Mat m;
    try {
        m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    } catch (const cv::Exception& e) {
        return Result<PgmImage>::error(path + ": " + e.what());
    }
    if (m.empty())
        return Result<PgmImage>::error(
            path + ": cannot read it as an image (missing, unreadable or not an image format)");
    std::string how = std::to_string(m.cols) + "x" + std::to_string(m.rows);
    if (m.channels() == 3 || m.channels() == 4) {
        cv::cvtColor(m, m, m.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
        how += " colour, converted to grey";
    } else if (m.channels() != 1) {
        return Result<PgmImage>::error(path + ": " + std::to_string(m.channels()) +
                                       " channels (grey or colour expected)");
    } else {
        how += " grey";
    }
    if (m.depth() != CV_8U && m.depth() != CV_16U) {
        return Result<PgmImage>::error(path + ": pixels are neither 8 nor 16 bit unsigned");
    }
    PgmImage out;
    out.width = m.cols;
    out.height = m.rows;
    out.bytes_per_pixel = m.depth() == CV_8U ? 1 : 2;
    how += out.bytes_per_pixel == 1 ? ", 8 bit" : ", 16 bit";
    const size_t row = static_cast<size_t>(m.cols) * out.bytes_per_pixel;
    out.data.resize(row * m.rows);
    for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<uint8_t>(y), row, out.data.data() + row * y);
    if (note) *note = how;
    return out;
}

Status write_grey_image(const std::string& path, const PgmImage& image) {
    if (ends_with_ci(path, ".pgm")) return write_pgm(path, image);
    if (image.bytes_per_pixel != 1 || image.data.size() != static_cast<size_t>(image.width) * image.height) {
        return Status::error(path + ": not an 8-bit grey image");
    }
    const cv::Mat m(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
    try {
        if (!cv::imwrite(path, m))
            return Status::error(path + ": cannot write (unknown extension or unwritable)");
    } catch (const cv::Exception& e) {
        return Status::error(path + ": " + e.what());
    }
    return Status::ok();
}

void to_mono8(const PgmImage& in, std::vector<uint8_t>& out) {
    const size_t n = static_cast<size_t>(in.width) * in.height;
    out.resize(n);
    if (in.bytes_per_pixel == 1) {
        std::copy_n(in.data.begin(), std::min(n, in.data.size()), out.begin());
    } else if (in.data.size() >= 2 * n) {
        mono16_high_byte(in.data.data(), in.width, in.height, static_cast<size_t>(in.width) * 2, out.data());
    }
}

}  // namespace nirtrack
