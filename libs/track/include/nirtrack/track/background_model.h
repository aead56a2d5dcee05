// A per-pixel model of the static background around the tracked markers
// (blob.background_model): what each pixel showed when no marker covered it.
//
// The background plane fitted to a ring around a blob cannot know the texture
// under the blob (tissue autofluorescence, a blood film's pattern): that
// texture's first moment pulls the centre by hundredths of a pixel, which a
// tool's pose turns into hundredths of a millimetre in z (docs/tracking.md,
// "Background model"). With a fixed camera and a scene
// behind the markers that does not move -- the tool tests: the robot moves the
// markers over the tissue -- each pixel is seen uncovered before a moving
// marker covers it and after it has passed; this model keeps that view.
//
// Learning: after each frame, the pixels of a band just outside each blob's
// background radius (and outside every blob's) that are below the blob
// threshold update a running mean (1/n for the first max_count views, then an
// exponential mean with that time constant).
// Use (BlobDetector): a blob's window is measured against the model only if
// every pixel of it was seen within max_age_frames, and the model, shifted by
// one offset, fits the blob's ring about as well as the ring's plane does --
// where the background moved (tissue moving with its markers), changed
// (exposure, gain), or was never seen (a still marker), the plane stays.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace nirtrack::track {

struct ImageView8;

struct BackgroundCircle {  // a blob's centre and the radius inside which it is not background
    double u = 0, v = 0, radius = 0;
};

// Calls f(x, y) for every pixel whose centre lies in the annulus
// r_in <= d < r_out about (u, v), inside width x height; every `row_step`-th row.
template <typename F>
void for_annulus(double u, double v, double r_in, double r_out, int width, int height, int row_step,
                 const F& f) {
    const double in2 = r_in * r_in, out2 = r_out * r_out;
    const int y0 = std::max(0, static_cast<int>(std::ceil(v - r_out))),
              y1 = std::min(height - 1, static_cast<int>(std::floor(v + r_out)));
    for (int y = y0; y <= y1; y += std::max(1, row_step)) {
        const double dy = y - v, dy2 = dy * dy;
        if (dy2 >= out2) continue;
        const double outer = std::sqrt(out2 - dy2);
        // [x_lo, x_hi]: inside the outer circle; (h_lo, h_hi): inside the inner one (skipped).
        int x_lo = static_cast<int>(std::ceil(u - outer)), x_hi = static_cast<int>(std::floor(u + outer));
        // d < r_out strictly, at both ends (whatever sqrt's rounding).
        if ((x_lo - u) * (x_lo - u) + dy2 >= out2) ++x_lo;
        if ((x_hi - u) * (x_hi - u) + dy2 >= out2) --x_hi;
        x_lo = std::max(0, x_lo);
        x_hi = std::min(width - 1, x_hi);
        int h_lo = x_hi + 1, h_hi = x_hi + 1;  // empty hole
        if (dy2 < in2) {
            const double hole = std::sqrt(in2 - dy2);
            h_lo = static_cast<int>(std::floor(u - hole)) + 1;  // first x with x > u - hole ...
            h_hi = static_cast<int>(std::ceil(u + hole)) - 1;   // ... last x with x < u + hole
        }
        for (int x = x_lo; x <= x_hi; ++x) {
            if (x >= h_lo && x <= h_hi) {
                x = h_hi;
                continue;
            }
            f(x, y);
        }
    }
}

class BackgroundModel {
public:
    // Starts the next frame; (re)allocates, forgetting everything, where the
    // image size changed.
    void begin_frame(int width, int height);
    // Learns the pixels of `image` in the band [r_in, r_out) about (u, v) that
    // are below `gray_min` and outside every circle of `covered`; a pixel not
    // seen within `max_age_frames` starts its mean afresh.
    void learn(const ImageView8& image, double u, double v, double r_in, double r_out, int gray_min,
               const std::vector<BackgroundCircle>& covered, int max_count, uint32_t max_age_frames);
    // Whether pixel (x, y) was learned within `max_age_frames` frames.
    bool fresh(int x, int y, uint32_t max_age_frames) const {
        const uint32_t s = seen_[static_cast<size_t>(y) * width_ + x];
        return s != 0 && frame_ - s <= max_age_frames;
    }
    float at(int x, int y) const { return mean_[static_cast<size_t>(y) * width_ + x]; }
    // Frames since pixel (x, y) was last learned (meaningful where fresh).
    uint32_t age(int x, int y) const { return frame_ - seen_[static_cast<size_t>(y) * width_ + x]; }
    int width() const { return width_; }
    int height() const { return height_; }
    uint32_t frame() const { return frame_; }
    bool empty() const { return width_ == 0; }

private:
    int width_ = 0, height_ = 0;
    uint32_t frame_ = 0;  // frames begun (1 for the first)
    std::vector<float> mean_;
    std::vector<uint32_t> seen_;          // frame of the last view; 0: never
    std::vector<uint8_t> count_;          // views averaged, up to max_count
    std::vector<BackgroundCircle> near_;  // learn(): the covered circles that reach its band
};

}  // namespace nirtrack::track
