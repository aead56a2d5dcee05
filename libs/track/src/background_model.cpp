#include "nirtrack/track/background_model.h"

#include <algorithm>
#include <cmath>

#include "nirtrack/track/blob_detector.h"

namespace nirtrack::track {

namespace {
struct InverseTable {  // 1 / n for n = 0..255 (0: unused)
    float v[256];
    InverseTable() {
        v[0] = 1.0f;
        for (int n = 1; n < 256; ++n) v[n] = 1.0f / static_cast<float>(n);
    }
    float operator[](int n) const { return v[n]; }
};
const InverseTable kInverse;
}  // namespace

void BackgroundModel::begin_frame(int width, int height) {
    if (width != width_ || height != height_) {
        width_ = width;
        height_ = height;
        const size_t n = static_cast<size_t>(width) * height;
        mean_.assign(n, 0.0f);
        seen_.assign(n, 0);
        count_.assign(n, 0);
        frame_ = 0;
    }
    if (++frame_ == 0) {  // wrapped (after 2^32 frames): forget, rather than call old views fresh
        std::fill(seen_.begin(), seen_.end(), 0);
        frame_ = 1;
    }
}

void BackgroundModel::learn(const ImageView8& image, double u, double v, double r_in, double r_out,
                            int gray_min, const std::vector<BackgroundCircle>& covered, int max_count,
                            uint32_t max_age_frames) {
    if (image.width != width_ || image.height != height_ || !(r_out > r_in) || !std::isfinite(u) ||
        !std::isfinite(v)) {
        return;
    }
    // The circles that can reach this band.
    near_.clear();
    for (const BackgroundCircle& c : covered) {
        const double d = std::hypot(c.u - u, c.v - v);
        if (d < r_out + c.radius && !(d + c.radius <= r_in))
            near_.push_back(c);  // not one wholly inside the band's hole (its own)
    }
    const int cap = std::clamp(max_count, 1, 255);
    for_annulus(u, v, r_in, r_out, width_, height_, 1, [&](int x, int y) {
        const uint8_t g = image.data[static_cast<size_t>(y) * image.stride + x];
        if (g >= gray_min) return;
        for (const BackgroundCircle& c : near_) {
            const double cx = x - c.u, cy = y - c.v;
            if (cx * cx + cy * cy < c.radius * c.radius) return;
        }
        const size_t i = static_cast<size_t>(y) * width_ + x;
        const uint32_t seen = seen_[i];
        if (seen == frame_) return;  // learned already in this frame (two bands overlap)
        int n = seen != 0 && frame_ - seen <= max_age_frames ? count_[i] : 0;  // a stale pixel starts afresh
        if (n < cap) count_[i] = static_cast<uint8_t>(++n);
        mean_[i] += (g - mean_[i]) * kInverse[n];
        seen_[i] = frame_;
    });
}

}  // namespace nirtrack::track
