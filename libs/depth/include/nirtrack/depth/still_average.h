// Averaging the raw frames of a still scene (depth.average_still; docs/depth.md,
// "Averaging a still scene"). The depth estimator's bias at low virtual depth
// grows with the pixel noise (about as its variance), so a calibration board
// held still is better measured on the mean of its frames: N frames lower the
// noise variance about N times. The frame is cut into blocks; each new frame
// is compared with the running mean block by block, and where it differs by
// more than the pixel noise allows, that part of the scene has moved and its
// mean starts again from the new frame. So a board held still is averaged even
// while something beside it moves. Plain library, no DDS.
#pragma once

#include <cstdint>
#include <vector>

#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/virtual_depth.h"

namespace nirtrack::depth {

class StillAverager {
public:
    // max_frames: a block's mean is of at most this many frames (once full,
    // an exponential mean of time constant max_frames). max_ratio: a block
    // is still if its mean squared difference from its mean is at most this
    // many times what the noise model expects. block_px: the blocks' side.
    explicit StillAverager(int max_frames, double max_ratio = 2.0, int block_px = 64);

    // Adds a frame and returns the mean, rounded to 8 bit, valid until the
    // next add(). A frame of another size restarts every block. Without a
    // valid noise model nothing is averaged: the frame itself comes back.
    RawView add(const RawView& frame, const PixelNoise& noise);

    int frames() const {
        return median_frames_;
    }  // the median block's frames in its mean (1: just restarted)
    double moved_share() const { return moved_share_; }  // share of the blocks the last frame restarted
    double last_ratio() const {
        return ratio_;
    }  // over the whole frame: squared difference / the noise's (0 after a new size)
    uint64_t restarts() const { return restarts_; }  // frames that restarted at least one block

private:
    int max_frames_;
    double max_ratio_;
    int block_;
    int width_ = 0, height_ = 0, bw_ = 0, bh_ = 0;
    int median_frames_ = 0;
    double moved_share_ = 0, ratio_ = 0;
    uint64_t restarts_ = 0;
    std::vector<float> mean_;
    std::vector<uint8_t> out_;
    std::vector<int> count_;                // per block
    std::vector<int> sorted_;               // count_'s copy for the median, kept across frames
    std::vector<double> diff2_, expected_;  // per block, kept across frames
};

}  // namespace nirtrack::depth
