// Eigen <-> OpenCV conversions inside the calibration library (OpenCV stays
// out of its public headers).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "nirtrack/calibrate/intrinsics.h"

namespace nirtrack::calibrate {

inline std::vector<cv::Point3d> to_cv(const std::vector<Eigen::Vector3d>& p) {
    std::vector<cv::Point3d> r;
    r.reserve(p.size());
    for (const auto& q : p) r.emplace_back(q.x(), q.y(), q.z());
    return r;
}

inline std::vector<cv::Point2d> to_cv(const std::vector<Eigen::Vector2d>& p) {
    std::vector<cv::Point2d> r;
    r.reserve(p.size());
    for (const auto& q : p) r.emplace_back(q.x(), q.y());
    return r;
}

inline cv::Mat camera_matrix(const CameraModel& m) {
    return (cv::Mat_<double>(3, 3) << m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
}

inline cv::Mat distortion(const CameraModel& m) {
    cv::Mat d(1, 5, CV_64F);
    for (int k = 0; k < 5; ++k) d.at<double>(0, k) = m.distortion[static_cast<size_t>(k)];
    return d;
}

inline Eigen::Isometry3d to_isometry(const cv::Mat& rvec, const cv::Mat& tvec) {
    cv::Mat R;
    cv::Rodrigues(rvec, R);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) t.linear()(r, c) = R.at<double>(r, c);
        t.translation()(r) = tvec.at<double>(r);
    }
    return t;
}

inline void to_rvec_tvec(const Eigen::Isometry3d& t, cv::Mat& rvec, cv::Mat& tvec) {
    cv::Mat R(3, 3, CV_64F);
    tvec = cv::Mat(3, 1, CV_64F);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R.at<double>(r, c) = t.linear()(r, c);
        tvec.at<double>(r) = t.translation()(r);
    }
    cv::Rodrigues(R, rvec);
}

}  // namespace nirtrack::calibrate
