// Rendered checkerboard views for the calibration tests: a camera like the
// bench's NIR camera, board poses, and a supersampled pinhole render.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "nirtrack/calibrate/board.h"
#include "nirtrack/calibrate/intrinsics.h"

namespace nirtrack::calibrate::test {

inline CameraModel truth_camera() {
    CameraModel m;
    m.width = 2048;
    m.height = 1088;
    m.fx = 2909.1;
    m.fy = 2909.1;
    m.cx = 1026.7;
    m.cy = 541.4;
    m.distortion = {-0.08, 0.02, 0.0004, -0.0003, 0.0};
    return m;
}

inline Eigen::Isometry3d pose(double x, double y, double z, double rx_deg, double ry_deg, double rz_deg) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    const double d = M_PI / 180.0;
    // Board z towards the camera: start turned 180 degrees about x.
    t.linear() = (Eigen::AngleAxisd(rz_deg * d, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(ry_deg * d, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(rx_deg * d, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(x, y, z);
    return t;
}

inline std::vector<Eigen::Isometry3d> view_poses() {
    std::vector<Eigen::Isometry3d> p;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < 16; ++k)
        p.push_back(pose(60 * u(rng), 25 * u(rng), 250 + 15 * u(rng), 25 * u(rng), 25 * u(rng), 30 * u(rng)));
    return p;
}

// A rendered board (pinhole without distortion), `n` x `n` samples per pixel
// (8 is the bench's accuracy), only inside the pixel rectangle [x0, x1) x
// [y0, y1) (negative x1 / y1: the whole image).
inline std::vector<uint8_t> render(const BoardSpec& spec, const CameraModel& m,
                                   const Eigen::Isometry3d& camera_T_board, int n = 3, int x0 = 0,
                                   int x1 = -1, int y0 = 0, int y1 = -1) {
    if (x1 < 0) x1 = m.width;
    if (y1 < 0) y1 = m.height;
    std::vector<uint8_t> img(static_cast<size_t>(m.width) * m.height, 60);
    const Eigen::Isometry3d board_T_camera = camera_T_board.inverse();
    const double hx = 0.5 * (spec.cols + 1) * spec.square_mm, hy = 0.5 * (spec.rows + 1) * spec.square_mm;
    for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
            double acc = 0;
            int hits = 0;
            for (int s = 0; s < n * n; ++s) {
                const Eigen::Vector3d d((x + ((s % n) + 0.5) / n - 0.5 - m.cx) / m.fx,
                                        (y + ((s / n) + 0.5) / n - 0.5 - m.cy) / m.fy, 1.0);
                const Eigen::Vector3d o = board_T_camera.translation(), dir = board_T_camera.linear() * d;
                const Eigen::Vector3d p = o + (-o.z() / dir.z()) * dir;
                if (std::abs(p.x()) > hx || std::abs(p.y()) > hy) continue;
                const int cx = static_cast<int>(std::floor((p.x() + hx) / spec.square_mm));
                const int cy = static_cast<int>(std::floor((p.y() + hy) / spec.square_mm));
                acc += ((cx + cy) & 1) ? 20 : 230;
                ++hits;
            }
            if (hits)
                img[static_cast<size_t>(y) * m.width + x] =
                    static_cast<uint8_t>((acc + (n * n - hits) * 60) / (n * n));
        }
    }
    return img;
}

}  // namespace nirtrack::calibrate::test
