// Depth at NIR pixels, from one organized depth frame of the plenoptic
// camera (seed paper: "3D point = median of the cloud projected within 5 px
// of the blob centre").
//
// build() moves every valid depth pixel into the NIR frame with
// nir_T_plenoptic and projects it into the (undistorted) NIR image once per
// depth frame, putting the points into a grid of cells as large as the query
// radius (a list per cell: O(points), sequential writes). A query then looks at the 3 x 3
// cells around a pixel only, so its cost depends on the point density near
// the marker, never on the size of the cloud -- the paper's full 3D searched
// the whole cloud per marker and fell to 1.9 Hz.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace nirtrack::track {

struct DepthGrid {                      // an organized depth image (plenoptic frame)
    const float* depth_mm = nullptr;    // width * height, NaN = invalid
    const float* confidence = nullptr;  // optional, same size
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct NirPinhole {  // undistorted NIR image model
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct DepthIndexStats {
    int64_t points_in = 0;       // valid depth pixels
    int64_t points_indexed = 0;  // landed in the NIR image
    int64_t rejected_confidence = 0;
    int64_t pixels_visited = 0;  // depth-grid pixels looked at (all of them without rois)
};

struct DepthQuery {
    bool valid = false;
    float z_mm = 0;       // median z (NIR frame) of the points within the radius
    float spread_mm = 0;  // median absolute deviation of those z
    int points = 0;
};

class DepthIndex {
public:
    // cell_px: query radius (5 px in the paper); min_confidence: points
    // below it are ignored.
    // rois: if given, only depth pixels in these rectangles of the depth grid
    // (around where the markers are expected) are projected -- the cost is then
    // that of the regions, whatever the size of the cloud; overlapping
    // regions are visited once (16 x 16 tiles).
    struct Roi {
        int x0, y0, x1, y1;  // half-open, depth-grid pixels
    };
    void build(const DepthGrid& grid, const Eigen::Isometry3d& nir_T_plenoptic, const NirPinhole& nir,
               double cell_px = 5.0, float min_confidence = 0.0f, const std::vector<Roi>* rois = nullptr,
               int step = 1);  // step > 1: every step-th row and column only
    DepthQuery query(double u_undistorted, double v_undistorted, double radius_px, int min_points = 3) const;
    // The surface a marker sits on, from the ring of points between
    // inner_px and outer_px around it (the marker's own dome excluded: the
    // depth estimator cannot follow a 2.5 mm dome, its z there is biased by
    // where the dome falls on the micro-lens grid): a plane z(u, v) fitted
    // to the ring (least squares, then again without the points more than
    // 3 median deviations off), evaluated at (u, v). spread_mm: median
    // absolute residual. Not valid with fewer than min_points, or points on
    // one side only (the plane would extrapolate).
    DepthQuery query_ring(double u_undistorted, double v_undistorted, double inner_px, double outer_px,
                          int min_points = 12) const;
    const DepthIndexStats& stats() const { return stats_; }
    bool empty() const { return stats_.points_indexed == 0; }

private:
    double cell_ = 5.0;
    int cells_x_ = 0, cells_y_ = 0;
    std::vector<int32_t> head_;        // per cell: newest point, -1 = none
    std::vector<int32_t> next_;        // per point: next point of the same cell
    std::vector<float> pu_, pv_, pz_;  // points (NIR pixel, z), in projection order
    std::vector<float> col_;           // per-column rx * R.col(0)
    std::vector<uint8_t> tiles_;       // roi mode: tiles to visit
    mutable std::vector<float> scratch_;
    mutable std::vector<float> ring_u_, ring_v_;
    DepthIndexStats stats_;
};

}  // namespace nirtrack::track
