// Bright-blob detection in mono8 NIR images: what ViSP vpDot2 does for the
// seed paper (gray thresholds, size and ellipse tests), with a better centre.
//
// A blob is an 8-connected component of pixels with gray_min <= I <= gray_max
// seeded inside a search rectangle (it may grow beyond it, up to a margin, so
// a blob on the rectangle's edge is not cut as vpDot2's is). For each blob:
//   - background b(x, y): a plane fitted to a ring of pixels around the blob
//     (a circle about the centre estimate; those below gray_min), or, where
//     the tracker's background model (background_model.h) saw every pixel of
//     the window uncovered and still fits the ring, that model; the ring's
//     median and noise variance;
//   - centre: intensity-weighted centroid with weights (I - b) in a circular
//     window (equivalent radius + margin, soft edge) re-centred on the
//     estimate a few times: the blob is truncated symmetrically, so the centre
//     does not move with the threshold or the sub-pixel position, and
//     blurred tails count;
//   - spread: weighted second central moments (px^2);
//   - centre covariance: sum w_i' (x_i - c)(x_i - c)^T * var_i / W^2 with var_i =
//     ring variance + shot_noise_dn * (I_i - b) -- the error propagation of
//     the weighted centroid under pixel noise, plus a floor;
//   - tests: area in [area_min, area_max]; ellipse test on the binary
//     moments: area / (4 pi sqrt(l1 l2)) within 1 +- ellipse_tolerance (1 for a
//     filled ellipse) and axis ratio sqrt(l1/l2) <= max_axis_ratio.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "nirtrack/track/background_model.h"

namespace nirtrack::track {

struct ImageView8 {
    const uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride = 0;  // bytes per row
    uint8_t at(int x, int y) const { return data[static_cast<size_t>(y) * stride + x]; }
};

struct PixelRect {  // half-open [x0, x1) x [y0, y1)
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool empty() const { return x1 <= x0 || y1 <= y0; }
    PixelRect clipped(int width, int height) const;
    static PixelRect around(double u, double v, double half_w, double half_h);
};

struct BlobParams {
    int gray_min = 100;  // seed paper / vpDot2: 100..255
    int gray_max = 255;
    int area_min_px = 12;
    int area_max_px = 20000;
    double ellipse_tolerance = 0.35;  // |fill - 1| <= tolerance
    double max_axis_ratio = 3.0;
    int centroid_margin_px =
        6;  // centroid window radius: the blob's equivalent radius plus this (tails of blurred blobs)
    int centroid_iterations = 3;        // re-centring of the window
    bool background_plane = true;       // background: a plane fitted to the ring (else its median)
    double centroid_floor_sigma = 2.0;  // weights max(0, I - b - k sigma_b): k
    int ring_px = 3;                    // background ring width ...
    double ring_gap_factor = 1.0;  // ... this many equivalent radii outside the blob's box (>= the margin)
    // The plane fitted to a circular ring centred on the current centre
    // estimate (soft edges, refitted at every re-centring): a blurred blob's
    // tails then fall on it symmetrically and do not tilt the plane. Off: a
    // rectangular ring around the blob's box, fitted once.
    bool background_annulus = true;
    // The per-pixel background model (background_model.h) under the blob where
    // it saw every pixel of the window within background_model_max_age_frames
    // and, shifted by one offset, fits the ring about as well as the plane
    // does (residual rms <= max_rms_ratio x the plane's); learned in a band
    // this wide outside each blob's background radius, averaging up to
    // background_model_views views.
    bool background_model = true;
    int background_model_band_px = 8;
    int background_model_max_age_frames = 600;
    int background_model_views = 32;
    double background_model_max_rms_ratio = 1.25;  // used only where its ring residual <= this x the plane's
    double background_model_extent_factor =
        4.0;                     // a blob's tails reach this x its rms radius: not learned inside
    int grow_margin_px = 64;     // how far a blob may grow beyond its search rectangle
    double shot_noise_dn = 0.1;  // DN of variance per DN of signal (camera conversion gain)
    double centre_sigma_floor_px = 0.02;
};

struct Blob {
    double u = 0, v = 0;                                 // weighted centroid, image (distorted) pixels
    double spread_xx = 0, spread_xy = 0, spread_yy = 0;  // weighted second moments, px^2
    double cov_xx = 0, cov_xy = 0, cov_yy = 0;           // covariance of (u, v), px^2
    int area_px = 0;
    float peak = 0, mean = 0;    // gray levels of the blob's pixels
    float background = 0;        // ring median
    float background_sigma = 0;  // ring noise
    double background_radius_px =
        0;  // pixels this far from the centre were taken as background (the ring's outer edge)
    bool background_from_model = false;  // the window measured against the background model, not the plane
    PixelRect bbox;
    double fill = 0;  // ellipse test value (1 = filled ellipse)
    double axis_ratio = 1;
};

struct DetectionStats {
    int components = 0;
    int rejected_size = 0;
    int rejected_shape = 0;
    int accepted = 0;
};

// Reusable buffers; one per thread. Components already visited in the current
// frame are not found again from an overlapping rectangle.
class BlobDetector {
public:
    // Starts a new frame (invalidates "visited" marks of the previous one).
    void begin_frame(const ImageView8& image);
    // The background model measure() may use (blob.background_model); null: none.
    void set_background_model(const BackgroundModel* model) { model_ = model; }
    // Appends the blobs seeded in `roi` that pass the tests.
    void detect(PixelRect roi, const BlobParams& params, std::vector<Blob>& out,
                DetectionStats* stats = nullptr);

private:
    bool measure(const BlobParams& params, Blob& blob);

    ImageView8 image_;
    const BackgroundModel* model_ = nullptr;
    std::vector<uint32_t> visited_;  // == generation_: visited in this frame
    uint32_t generation_ = 0;
    std::vector<int32_t> stack_, pixels_;
    struct RingPixel {
        float dx, dy, g, a;  // offset from the plane's origin, gray, weight (a soft edge's)
    };
    // The plane b0 + gx dx + gy dy fitted to the ring by weighted least squares,
    // twice: the second time without pixels more than 2 sigma above the first
    // fit (leftover tails, specks). `plane` out: b0, gx, gy; false (and
    // `plane` unset) if the first fit fails.
    static bool fit_plane(const std::vector<RingPixel>& ring, double plane[3]);
    // Whether the background model may stand in for the plane under a blob
    // centred at (u, v) with window radius R (blob.background_model): it saw
    // every pixel the window can reach recently, and, shifted by one offset,
    // fits `ring` (offsets from (ring_u, ring_v)) about as well as `plane`
    // does. `offset` out: the shift.
    bool model_fits(const BlobParams& p, double u, double v, double R, const std::vector<RingPixel>& ring,
                    double ring_u, double ring_v, const double plane[3], float& offset);
    std::vector<RingPixel> ring_, annulus_;  // the box ring, the circular ring
    std::vector<RingPixel> model_residual_;  // background model: its residuals on the ring
};

}  // namespace nirtrack::track
