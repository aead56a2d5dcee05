#include "nirtrack/calibrate/board.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace nirtrack::calibrate {

Eigen::Vector3d BoardSpec::corner(int i, int j) const {
    return {(i - 0.5 * (cols - 1)) * square_mm, (j - 0.5 * (rows - 1)) * square_mm, 0.0};
}

std::vector<Eigen::Vector3d> BoardSpec::object_points() const {
    std::vector<Eigen::Vector3d> p;
    p.reserve(static_cast<size_t>(corner_count()));
    for (int j = 0; j < rows; ++j) {
        for (int i = 0; i < cols; ++i) p.push_back(corner(i, j));
    }
    return p;
}

Status BoardSpec::validate() const {
    if (cols < 3 || rows < 3)
        return Status::error("board: at least 3 x 3 inner corners (got " + std::to_string(cols) + " x " +
                             std::to_string(rows) + ")");
    if (cols == rows)
        return Status::error("board: inner corners must differ in the two directions (got " +
                             std::to_string(cols) + " x " + std::to_string(rows) +
                             "), or the orientation is ambiguous");
    if (!(square_mm > 0) || !std::isfinite(square_mm))
        return Status::error("board: square size must be > 0 mm");
    return Status::ok();
}

namespace {
// Mean grey level inside the quad of corners (i,j)..(i+1,j+1), sampled on its inner half.
double quad_level(const cv::Mat& img, const std::vector<Eigen::Vector2d>& c, int cols, int i, int j) {
    const Eigen::Vector2d p00 = c[static_cast<size_t>(j * cols + i)],
                          p10 = c[static_cast<size_t>(j * cols + i + 1)];
    const Eigen::Vector2d p01 = c[static_cast<size_t>((j + 1) * cols + i)],
                          p11 = c[static_cast<size_t>((j + 1) * cols + i + 1)];
    double sum = 0;
    int n = 0;
    for (int a = 0; a < 5; ++a) {
        for (int b = 0; b < 5; ++b) {
            const double s = 0.25 + 0.125 * a, t = 0.25 + 0.125 * b;
            const Eigen::Vector2d p =
                (1 - s) * (1 - t) * p00 + s * (1 - t) * p10 + (1 - s) * t * p01 + s * t * p11;
            const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
            if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
            sum += img.at<uint8_t>(y, x);
            ++n;
        }
    }
    return n ? sum / n : 0.0;
}

// The saddle point of f(x, y) = a x^2 + b xy + c y^2 + d x + e y + g fitted
// (least squares) to the smoothed image around each corner, the window
// resampled at the estimate until it moves less than 1e-3 px. A corner whose
// fit is no saddle or runs away keeps its cornerSubPix position. Only the
// board's part of the image is smoothed (with the kernel's reach around it,
// so the values are those of smoothing the whole frame).
void refine_saddle(const cv::Mat& gray, std::vector<cv::Point2f>& corners, double sigma, int r) {
    if (corners.empty()) return;
    const int ksize = cvRound(sigma * 8 + 1) | 1;  // OpenCV's own choice for float images
    const cv::Rect image(0, 0, gray.cols, gray.rows);
    const cv::Rect board = cv::boundingRect(corners);
    const int reach = 2 * r + 2;  // how far a window may wander before the fit gives up
    const cv::Rect windows =
        cv::Rect(board.x - reach, board.y - reach, board.width + 2 * reach, board.height + 2 * reach) & image;
    const int k = ksize / 2;
    const cv::Rect source =
        cv::Rect(windows.x - k, windows.y - k, windows.width + 2 * k, windows.height + 2 * k) & image;
    cv::Mat f, smooth;
    gray(source).convertTo(f, CV_32F);
    cv::GaussianBlur(f, smooth, cv::Size(ksize, ksize), sigma);
    const int n = 2 * r + 1;
    // Normal equations of the fit: the window's design matrix is fixed.
    cv::Mat A(n * n, 6, CV_64F);
    for (int y = -r, i = 0; y <= r; ++y) {
        for (int x = -r; x <= r; ++x, ++i) {
            double* row = A.ptr<double>(i);
            row[0] = x * x;
            row[1] = x * y;
            row[2] = y * y;
            row[3] = x;
            row[4] = y;
            row[5] = 1;
        }
    }
    cv::Mat pinv;
    cv::invert(A, pinv, cv::DECOMP_SVD);
    // Window centres must keep the window (and its bilinear taps) inside `windows`.
    const double x_lo = windows.x + r + 1, y_lo = windows.y + r + 1;
    const double x_hi = windows.x + windows.width - r - 2, y_hi = windows.y + windows.height - r - 2;
    cv::Mat patch, patch_d;
    for (auto& c : corners) {
        cv::Point2d q(c.x, c.y);
        bool ok = false;
        for (int it = 0; it < 10; ++it) {
            if (q.x < x_lo || q.y < y_lo || q.x > x_hi || q.y > y_hi) break;
            const cv::Point2f in_source(static_cast<float>(q.x - source.x),
                                        static_cast<float>(q.y - source.y));
            cv::getRectSubPix(smooth, cv::Size(n, n), in_source, patch, CV_32F);
            patch.reshape(1, n * n).convertTo(patch_d, CV_64F);
            const cv::Mat p = pinv * patch_d;
            const double a = p.at<double>(0), b = p.at<double>(1), cc = p.at<double>(2), d = p.at<double>(3),
                         e = p.at<double>(4);
            const double det = 4 * a * cc - b * b;
            if (!(det < 0)) break;  // not a saddle
            const double dx = (-2 * cc * d + b * e) / det, dy = (b * d - 2 * a * e) / det;
            if (!(std::abs(dx) < 0.5 * r && std::abs(dy) < 0.5 * r)) break;
            q.x += dx;
            q.y += dy;
            if (std::hypot(dx, dy) < 1e-3) {
                ok = true;
                break;
            }
        }
        if (ok && std::hypot(q.x - c.x, q.y - c.y) < 1.0)
            c = cv::Point2f(static_cast<float>(q.x), static_cast<float>(q.y));
    }
}
}  // namespace

BoardDetection detect_board(const GrayView& view, const BoardSpec& spec, const DetectOptions& options) {
    BoardDetection out;
    if (!view.data || view.width <= 0 || view.height <= 0 || view.stride < view.width) {
        out.why_not = "empty image";
        return out;
    }
    const cv::Mat full(view.height, view.width, CV_8UC1, const_cast<uint8_t*>(view.data),
                       static_cast<size_t>(view.stride));
    const double scale = view.width > options.detect_max_width
                             ? static_cast<double>(options.detect_max_width) / view.width
                             : 1.0;
    cv::Mat small;
    if (scale < 1.0) {
        cv::resize(full, small, cv::Size(), scale, scale, cv::INTER_AREA);
    } else {
        small = full;
    }
    std::vector<cv::Point2f> found;
    const cv::Size pattern(spec.cols, spec.rows);
    // The sector-based detector: unlike the classic one it needs no white
    // margin around the board (the bench's board, like many printed ones, has
    // its outer squares on the background).
    bool ok = false;
    try {
        ok = cv::findChessboardCornersSB(small, pattern, found, cv::CALIB_CB_NORMALIZE_IMAGE);
    } catch (const cv::Exception& e) {
        out.why_not = std::string("corner detection failed: ") + e.what();
        return out;
    }
    if (!ok || static_cast<int>(found.size()) != spec.corner_count()) {
        out.why_not = "board not found (not wholly in view, too small, blurred or too dark)";
        return out;
    }
    for (auto& p : found) {
        p.x = static_cast<float>((p.x + 0.5) / scale - 0.5);
        p.y = static_cast<float>((p.y + 0.5) / scale - 0.5);
    }
    // Window: at most a quarter of the smallest corner spacing, so it never reaches the next corner.
    double spacing = std::numeric_limits<double>::max();
    for (int j = 0; j < spec.rows; ++j) {
        for (int i = 0; i + 1 < spec.cols; ++i) {
            const auto& a = found[static_cast<size_t>(j * spec.cols + i)];
            const auto& b = found[static_cast<size_t>(j * spec.cols + i + 1)];
            spacing = std::min(spacing, static_cast<double>(std::hypot(a.x - b.x, a.y - b.y)));
        }
    }
    const int win = std::clamp(static_cast<int>(spacing / 4), 2, options.subpix_window_px);
    cv::cornerSubPix(full, found, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
    if (options.saddle_sigma_px > 0) {
        refine_saddle(full, found, options.saddle_sigma_px,
                      std::clamp(static_cast<int>(spacing / 4), 2, std::max(2, options.saddle_radius_px)));
    }
    std::vector<Eigen::Vector2d> c(found.size());
    for (size_t k = 0; k < found.size(); ++k) c[k] = {found[k].x, found[k].y};

    // Handedness: with z towards the camera, board x and y appear with a
    // negative image-plane cross product (image y points down).
    const Eigen::Vector2d ex = c[1] - c[0], ey = c[static_cast<size_t>(spec.cols)] - c[0];
    if (ex.x() * ey.y() - ex.y() * ey.x() > 0) {
        for (int j = 0; j < spec.rows; ++j) {
            std::reverse(c.begin() + j * spec.cols, c.begin() + (j + 1) * spec.cols);
        }
    }
    // 180-degree turn: the origin square's colour.
    const double origin = quad_level(full, c, spec.cols, 0, 0);
    const double next = quad_level(full, c, spec.cols, 1, 0);
    out.contrast_dn = std::abs(origin - next);
    if (out.contrast_dn < options.min_contrast_dn) {
        out.why_not = "board contrast " + std::to_string(static_cast<int>(out.contrast_dn)) +
                      " DN is below " + std::to_string(static_cast<int>(options.min_contrast_dn)) +
                      " DN (too dark or blurred)";
        return out;
    }
    if ((origin > next) != spec.origin_square_white) std::reverse(c.begin(), c.end());
    out.corners = std::move(c);
    out.found = true;
    return out;
}

double max_corner_shift(const BoardDetection& a, const BoardDetection& b) {
    if (!a.found || !b.found || a.corners.size() != b.corners.size())
        return std::numeric_limits<double>::infinity();
    double m = 0;
    for (size_t k = 0; k < a.corners.size(); ++k) m = std::max(m, (a.corners[k] - b.corners[k]).norm());
    return m;
}

}  // namespace nirtrack::calibrate
