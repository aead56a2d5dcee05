#include "nirtrack/console/frame_encoder.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace nirtrack::console {

Result<std::string> encode_jpeg(const msg::Image& image, int max_width_px, int quality) {
    const std::string encoding = image.encoding().to_string();
    const int bytes_per_pixel = encoding == "mono8" ? 1 : encoding == "mono16" ? 2 : 0;
    if (bytes_per_pixel == 0)
        return Result<std::string>::error("image encoding '" + encoding + "' is not mono8 or mono16");
    const uint64_t w = image.width_px(), h = image.height_px(), step = image.step_bytes();
    if (w == 0 || h == 0 || w > 65535 || h > 65535) {
        return Result<std::string>::error("image size " + std::to_string(w) + "x" + std::to_string(h) +
                                          " is not usable");
    }
    if (step < w * bytes_per_pixel) {
        return Result<std::string>::error("image step " + std::to_string(step) + " is less than a row of " +
                                          std::to_string(w) + " " + encoding + " pixels");
    }
    if (image.data().size() < step * h) {
        return Result<std::string>::error("image has " + std::to_string(image.data().size()) + " bytes, " +
                                          std::to_string(w) + "x" + std::to_string(h) + " needs " +
                                          std::to_string(step * h));
    }
    const cv::Mat raw(static_cast<int>(h), static_cast<int>(w), bytes_per_pixel == 1 ? CV_8UC1 : CV_16UC1,
                      const_cast<uint8_t*>(image.data().data()), static_cast<size_t>(step));
    cv::Mat mono8;
    if (bytes_per_pixel == 2) {
        raw.convertTo(mono8, CV_8U, 1.0 / 256.0);
    } else {
        mono8 = raw;
    }
    cv::Mat scaled = mono8;
    if (max_width_px > 0 && static_cast<int>(w) > max_width_px) {
        const double f = static_cast<double>(max_width_px) / static_cast<double>(w);
        cv::resize(mono8, scaled, cv::Size(max_width_px, std::max(1, static_cast<int>(h * f + 0.5))), 0, 0,
                   cv::INTER_AREA);
    }
    std::vector<uint8_t> jpeg;
    if (!cv::imencode(".jpg", scaled, jpeg, {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)})) {
        return Result<std::string>::error("JPEG encoding failed");
    }
    return std::string(jpeg.begin(), jpeg.end());
}

}  // namespace nirtrack::console
