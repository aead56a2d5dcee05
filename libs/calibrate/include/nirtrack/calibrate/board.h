// The calibration checkerboard: its geometry, corner detection (OpenCV's
// sector-based detector) with sub-pixel refinement, and a fixed orientation of the detected corners so
// that every camera names the same corner the same way (needed to relate two
// cameras' views of one board). Plain library, no DDS.
//
// Board frame: origin at the board centre, x along the rows of inner
// corners, y along the columns, z out of the printed face (towards the
// cameras). Inner corner (i, j) (i = 0..cols-1 along x, j = 0..rows-1) is at
// ((i - (cols-1)/2) s, (j - (rows-1)/2) s, 0). The square between inner
// corners (0,0) and (1,1) is white when `origin_square_white` (the bench's
// board); the opposite orientation has a black square there, which is how a
// 180-degree turn of the board is told apart.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::calibrate {

struct BoardSpec {
    int cols = 10;  // inner corners along x (11 squares)
    int rows = 9;   // inner corners along y (10 squares)
    double square_mm = 5.0;
    bool origin_square_white = true;

    int corner_count() const { return cols * rows; }
    Eigen::Vector3d corner(int i, int j) const;
    std::vector<Eigen::Vector3d> object_points() const;  // row-major: index j * cols + i
    Status validate() const;
};

// An 8-bit grey image (not owned).
struct GrayView {
    const uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride = 0;  // bytes per row
};

struct BoardDetection {
    bool found = false;
    std::vector<Eigen::Vector2d> corners;  // image pixels (distorted), object_points() order
    std::string why_not;                   // when !found: "no board", "board at the image edge", ...
    double contrast_dn = 0;                // white minus black square level
};

struct DetectOptions {
    // Detection runs on an image downscaled to at most this width (speed);
    // the corners are then refined on the full image.
    int detect_max_width = 1024;
    int subpix_window_px = 5;  // half size of the cornerSubPix window at full resolution
    // Then each corner as the saddle point of a quadratic fitted to the
    // image smoothed by saddle_sigma_px, over a (2 r + 1)^2 window centred on
    // the estimate, r = saddle_radius_px or a quarter of the corner spacing
    // (0: cornerSubPix only). On exact renders of the bench's board: 0.002 to
    // 0.005 px from the truth, cornerSubPix alone 0.07 px.
    double saddle_sigma_px = 2.0;
    int saddle_radius_px = 6;
    double min_contrast_dn = 20;
};

BoardDetection detect_board(const GrayView& image, const BoardSpec& spec, const DetectOptions& options = {});

// Largest corner displacement between two detections of the same board, px
// (infinity when either is missing): the stillness test for new views.
double max_corner_shift(const BoardDetection& a, const BoardDetection& b);

}  // namespace nirtrack::calibrate
