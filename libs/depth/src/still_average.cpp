#include "nirtrack/depth/still_average.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::depth {

StillAverager::StillAverager(int max_frames, double max_ratio, int block_px)
    : max_frames_(std::max(1, max_frames)), max_ratio_(max_ratio), block_(std::max(4, block_px)) {}

RawView StillAverager::add(const RawView& f, const PixelNoise& noise) {
    if (max_frames_ <= 1 || !noise.valid || !(noise.dn_per_e >= 0) || !(noise.floor_dn2 >= 0)) {
        median_frames_ = 1;
        moved_share_ = ratio_ = 0;
        width_ = 0;  // the next frame with a noise model restarts
        return f;
    }
    const bool fresh = f.width != width_ || f.height != height_;
    if (fresh) {
        width_ = f.width;
        height_ = f.height;
        bw_ = (width_ + block_ - 1) / block_;
        bh_ = (height_ + block_ - 1) / block_;
        mean_.assign(static_cast<size_t>(width_) * height_, 0.0f);
        out_.assign(mean_.size(), 0);
        count_.assign(static_cast<size_t>(bw_) * bh_, 0);
    }
    // The test: with the scene still, x - mean has the variance
    // sigma^2(level) (1 + 1/k) (the mean of k frames has sigma^2/k); summed
    // over a block of 64 x 64 pixels the ratio is 1 within ~0.03. Saturated
    // pixels have no noise: left out. (The noise model's floor holds the
    // rounding to whole DN.)
    diff2_.assign(count_.size(), 0.0);
    expected_.assign(count_.size(), 0.0);
    for (int y = 0; y < height_; ++y) {
        const uint8_t* row = f.data + static_cast<size_t>(y) * f.stride;
        const float* m = mean_.data() + static_cast<size_t>(y) * width_;
        const size_t brow = static_cast<size_t>(y / block_) * bw_;
        for (int bx = 0; bx < bw_; ++bx) {
            if (count_[brow + bx] == 0) continue;
            double d2 = 0, e = 0;
            const int x1 = std::min(width_, (bx + 1) * block_);
            for (int x = bx * block_; x < x1; ++x) {
                if (row[x] >= 255 || m[x] >= 254.5f) continue;
                const double d = row[x] - m[x];
                d2 += d * d;
                e += noise.dn_per_e * std::max(0.0f, m[x]) + noise.floor_dn2;
            }
            diff2_[brow + bx] += d2;
            expected_[brow + bx] += e;
        }
    }
    double d2_all = 0, e_all = 0;
    int moved = 0;
    for (size_t b = 0; b < count_.size(); ++b) {
        const int k = count_[b];
        if (k == 0) continue;
        const double e = expected_[b] * (1.0 + 1.0 / k);
        d2_all += diff2_[b];
        e_all += e;
        if (!(e > 0) || diff2_[b] > max_ratio_ * e) {
            count_[b] = 0;  // restarted below
            ++moved;
        }
    }
    ratio_ = e_all > 0 ? d2_all / e_all : 0.0;
    moved_share_ = fresh ? 1.0 : static_cast<double>(moved) / static_cast<double>(count_.size());
    if (moved > 0 && !fresh) ++restarts_;
    for (int y = 0; y < height_; ++y) {
        const uint8_t* row = f.data + static_cast<size_t>(y) * f.stride;
        float* m = mean_.data() + static_cast<size_t>(y) * width_;
        uint8_t* o = out_.data() + static_cast<size_t>(y) * width_;
        const size_t brow = static_cast<size_t>(y / block_) * bw_;
        for (int bx = 0; bx < bw_; ++bx) {
            // count_ is the frames already in the mean; the new one weighs 1/(count + 1).
            const int k = std::min(count_[brow + bx] + 1, max_frames_);
            const float w = 1.0f / static_cast<float>(k);
            const int x1 = std::min(width_, (bx + 1) * block_);
            for (int x = bx * block_; x < x1; ++x) {
                m[x] += w * (static_cast<float>(row[x]) - m[x]);
                o[x] = static_cast<uint8_t>(std::lround(std::clamp(m[x], 0.0f, 255.0f)));
            }
        }
    }
    for (int& k : count_) k = std::min(k + 1, max_frames_);
    sorted_.assign(count_.begin(), count_.end());
    std::nth_element(sorted_.begin(), sorted_.begin() + static_cast<long>(sorted_.size() / 2), sorted_.end());
    median_frames_ = sorted_[sorted_.size() / 2];
    return RawView{out_.data(), width_, height_, width_};
}

}  // namespace nirtrack::depth
