// Virtual depth from a raw focused-plenoptic image, per micro-lens, by
// matching each micro-image against its neighbours along their baselines
// (the focused plenoptic camera's model: Perwass and Wietke, "Single lens
// 3D-camera with extended depth-of-field", Proc. SPIE 8291, 2012: a point at
// virtual depth v seen by two lenses with
// baseline b (lens centres, px) appears at x in one micro-image and at
// x + b (1 - 1/v) in the other, i.e. shifted by |b|/v relative to the lens
// centres; v = k D / Delta). Multi-baseline: the 6 first-ring neighbours and
// farther rings add their costs. Plain library, no DDS; the per-lens search
// itself is match_kernel.h, shared with the CUDA backend.
//
// Per lens: the texture test (standard deviation of the micro-image) comes
// first; then inverse virtual depth w = 1/v is swept over [1/v_max, 1/v_min]
// (disparity is linear in w), the cost is 1 - ZNCC over the pixels both
// micro-images see (so vignetting and gain differences cancel), averaged over
// the neighbours with enough overlap; the minimum is refined by a parabola,
// and the confidence is how much deeper the minimum is than the cost's
// median over the sweep.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "nirtrack/depth/match_kernel.h"
#include "nirtrack/geometry/plenoptic_geometry.h"

namespace nirtrack::depth {

struct RawView {
    const uint8_t* data = nullptr;
    int width = 0, height = 0, stride = 0;
    float at(int x, int y) const { return data[static_cast<size_t>(y) * stride + x]; }
};

struct LensNeighbour {
    int index = -1;               // into MicroLensGrid::lenses()
    Eigen::Vector2d baseline_px;  // lens centre of the neighbour minus this lens's, sensor px
    double distance_pitches = 1;  // |baseline| / lens pitch (1, sqrt 3, 2, ...)
};

struct Lens {
    int i = 0, j = 0, type = 0;
    Eigen::Vector2d image_center_px;        // micro-image centre on the sensor
    Eigen::Vector2d lens_center_px;         // micro-lens centre (sensor px units)
    std::vector<LensNeighbour> neighbours;  // matched against: up to max_ring_pitches, nearest first
    std::vector<LensNeighbour> nearby;      // for filtering estimates: up to filter_pitches, nearest first
};

class MicroLensGrid {
public:
    // Lenses whose whole usable micro-image lies on the sensor; neighbours
    // up to `max_ring_pitches` lens pitches away (1: the 6 first-ring ones;
    // 2: also the sqrt(3) and 2-pitch ones); `nearby` lenses up to
    // `filter_pitches` (the estimate filter's neighbourhood).
    MicroLensGrid(const geometry::PlenopticGeometry& g, double max_ring_pitches = 2.0,
                  double filter_pitches = 3.0);
    const std::vector<Lens>& lenses() const { return lenses_; }
    const geometry::PlenopticGeometry& geometry() const { return g_; }
    int index_of(int i, int j) const;  // -1 if not in the grid
    // Unique per grid ever built in this process (what backends key their
    // uploaded tables by; an address could be reused by a new grid).
    uint64_t id() const { return id_; }

private:
    geometry::PlenopticGeometry g_;
    uint64_t id_;
    std::vector<Lens> lenses_;
    std::vector<int> index_;  // (j * columns + i) -> lens index
};

struct MatchParams {
    double v_min = 1.7;   // virtual depth search range: beyond the working range's (the bench's 2.0..7.2) at
    double v_max = 10.0;  // both ends, or the estimates there pile up at the range's end (docs/depth.md)
    int steps = 36;       // 1/v resolution: coarse sweep steps/3 samples, fine sweep 3 per coarse step
    double presmooth = 0.25;  // side weight of a [a, 1-2a, a] separable smoothing of each disc's
                              // vignetting-corrected pixels (0: none); correlates the pixel noise so that
                              // the bilinear lookup averages it nearly alike at every sub-pixel shift,
                              // which otherwise biases v (see docs/depth.md)
    double radius_fraction = 1.0;   // disc used: this fraction of the usable radius, at most radius - 1 px
    double min_texture_dn = 2.5;    // texture test: micro-image standard deviation
    int min_overlap_px = 10;        // a neighbour counts when both see this many pixels
    double min_confidence = 0.15;   // estimates below this are reported invalid
    bool coarse_first_ring = true;  // coarse sweep against the first ring only (fine sweep: all)
    bool edge_samples =
        true;  // coarse sweep one sample beyond each end of the range (no edge selection bias)
    bool fixed_support =
        true;  // the fine sweep matches each neighbour over one pixel set (no window change within it)
    bool median_filter = true;  // replace each estimate by the median of it and its valid first ring
    double outlier_ratio =
        0.15;  // ... and drop it if it differs from that median by more than this (relative)
    double smooth_pitches = 3.0;  // then average the estimates this close (lens pitches) ...
    double smooth_ratio =
        0.08;  // ... that agree with the median within this (relative): no smoothing across edges,
    double smooth_sigmas =
        4.0;  // ... or within this many times the frame's single-lens noise where that is larger
    // The fine sweep's cost is corrected for the pixel noise (docs/depth.md, "The noise-corrected cost").
    // The noise model, variance = dn_per_e * DN + floor_dn2 (photon transfer): these two as given (both 0:
    // no correction; DepthEngine::set_noise_model replaces them), or with noise_auto estimated from the
    // frames themselves every noise_every frames (pixel_noise.h; biased high on finely textured scenes).
    bool noise_auto = false;
    int noise_every = 10;
    // The share of the expected noise removed from the variances (1: all). Removing all of it takes
    // the noise-induced bias out but makes each estimate noisier (it divides by the smaller
    // noise-free variances); half of it gave the best dense depth on the bench (docs/depth.md).
    double noise_correction = 0.5;
    double noise_dn_per_e = 0.0;
    double noise_floor_dn2 = 0.0;
};

struct LensDepth {
    float v = 0;           // virtual depth (NaN if invalid)
    float confidence = 0;  // 0..1
    float texture = 0;     // micro-image standard deviation, DN
    uint8_t neighbours_used = 0;
};

// Radial vignetting of the micro-images (mean intensity against distance
// from the micro-image centre, averaged over all lenses, normalised to 1 at
// its maximum), estimated from the raw image itself: without a flat-field
// image, the vignetting is the strongest "texture" of every micro-image and
// matching would align it instead of the scene. Fine bins, linearly
// interpolated: at the rim the roll-off is steep, and a piecewise-constant
// profile leaves a residual ring that pulls matches towards aligned discs.
struct Vignetting {
    double bin_px = 0.1;
    std::vector<float> gain;  // per radius bin (value at the bin centre); >= a floor
    float at(double radius_px) const;
};
Vignetting estimate_vignetting(const RawView& raw, const MicroLensGrid& grid);

// The image the matching works on: raw / vignetting inside every micro-image
// disc (radius = half the usable diameter), 0 outside, as float.
struct PreparedImage {
    int width = 0, height = 0;
    std::vector<float> data;
    std::vector<float> noise;  // each pixel's noise variance (empty: no noise model)
    kernel::Image view() const {
        return {data.data(), width, height, noise.empty() ? nullptr : noise.data()};
    }
    // Bilinear value at (x, y); -1 outside the image.
    float bilinear(double x, double y) const;
};
// `matched` (optional, one flag per lens): only those lenses will be matched,
// so only their micro-images and their neighbours' are prepared.
void prepare_image(const RawView& raw, const MicroLensGrid& grid, const Vignetting& vignetting,
                   PreparedImage& out, const std::vector<uint8_t>* matched = nullptr, double presmooth = 0.0,
                   double noise_dn_per_e = 0.0, double noise_floor_dn2 = 0.0);

// The grid as the kernel's plain tables, and the parameters as its config
// (the disc radius is limited so that bilinear taps stay inside the disc).
struct MatchTables {
    std::vector<kernel::LensEntry> lenses;
    std::vector<kernel::NeighbourEntry> neighbours;
};
MatchTables make_tables(const MicroLensGrid& grid);
// Marks the lenses to match (nullptr: all) in the tables, in place.
void select_lenses(MatchTables& tables, const std::vector<uint8_t>* selected);
kernel::Config kernel_config(const MicroLensGrid& grid, const MatchParams& p);

// Virtual depth of every lens of the grid (same order as grid.lenses()).
// threads <= 1: this thread only. Without `vignetting`, it is estimated.
// `selected` (optional, one flag per lens): only those lenses are estimated
// (targeted mode); the others stay invalid. CPU backend.
std::vector<LensDepth> estimate_virtual_depth(const RawView& raw, const MicroLensGrid& grid,
                                              const MatchParams& p, int threads = 1,
                                              const Vignetting* vignetting = nullptr,
                                              const std::vector<uint8_t>* selected = nullptr);

// The same on a prepared image and tables (what both backends share).
std::vector<LensDepth> match_prepared(const PreparedImage& image, const MatchTables& tables,
                                      const kernel::Config& c, int threads);

// The per-lens kernel outputs as LensDepth.
std::vector<LensDepth> to_lens_depth(const std::vector<kernel::Output>& raw);

// Median of the valid estimates (NaN if none).
float median_virtual_depth(const std::vector<LensDepth>& depth);

// Median over each lens and its valid first ring, then a confidence-weighted
// mean of the agreeing estimates within smooth_pitches (see MatchParams).
void filter_virtual_depth(const MicroLensGrid& grid, const MatchParams& p, std::vector<LensDepth>& depth);

}  // namespace nirtrack::depth
