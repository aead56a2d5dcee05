#include "nirtrack/calibrate/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "nirtrack/calibrate/cv_convert.h"

namespace nirtrack::calibrate {

CameraModel guess_model(int width, int height, double focal_px) {
    CameraModel m;
    m.width = width;
    m.height = height;
    m.fx = m.fy = focal_px;
    m.cx = 0.5 * (width - 1);
    m.cy = 0.5 * (height - 1);
    return m;
}

BoardPose board_pose(const CameraModel& model, const BoardSpec& spec,
                     const std::vector<Eigen::Vector2d>& corners) {
    BoardPose out;
    if (static_cast<int>(corners.size()) != spec.corner_count()) return out;
    const std::vector<cv::Point3d> obj = to_cv(spec.object_points());
    const std::vector<cv::Point2d> img = to_cv(corners);
    cv::Mat rvec, tvec;
    try {
        if (!cv::solvePnP(obj, img, camera_matrix(model), distortion(model), rvec, tvec, false,
                          cv::SOLVEPNP_IPPE))
            return out;
        cv::solvePnPRefineLM(obj, img, camera_matrix(model), distortion(model), rvec, tvec);
    } catch (const cv::Exception&) {
        return out;
    }
    out.camera_T_board = to_isometry(rvec, tvec);
    const auto proj = project(model, out.camera_T_board, spec.object_points());
    double ss = 0;
    for (size_t k = 0; k < proj.size(); ++k) ss += (proj[k] - corners[k]).squaredNorm();
    out.rms_px = std::sqrt(ss / static_cast<double>(proj.size()));
    out.valid = std::isfinite(out.rms_px) && out.camera_T_board.translation().z() > 0;
    return out;
}

std::vector<Eigen::Vector2d> project(const CameraModel& model, const Eigen::Isometry3d& camera_T_board,
                                     const std::vector<Eigen::Vector3d>& points) {
    cv::Mat rvec, tvec;
    to_rvec_tvec(camera_T_board, rvec, tvec);
    std::vector<cv::Point2d> out;
    cv::projectPoints(to_cv(points), rvec, tvec, camera_matrix(model), distortion(model), out);
    std::vector<Eigen::Vector2d> r(out.size());
    for (size_t k = 0; k < out.size(); ++k) r[k] = {out[k].x, out[k].y};
    return r;
}

namespace {
// Board tilt about the camera x and y axes (0 when the board faces the camera).
Eigen::Vector2d tilt(const Eigen::Isometry3d& camera_T_board) {
    const Eigen::Vector3d n =
        camera_T_board.linear().col(2);  // board z, towards the camera: about (0, 0, -1)
    return {std::atan2(n.y(), -n.z()), std::atan2(n.x(), -n.z())};
}

struct Solve {
    CameraModel model;
    std::vector<double> view_rms;
    std::vector<Eigen::Isometry3d> poses;
};

Result<Solve> solve(const BoardSpec& spec, const std::vector<const std::vector<Eigen::Vector2d>*>& views,
                    int width, int height, const IntrinsicsOptions& o) {
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    std::vector<cv::Point3f> board;
    for (const auto& p : spec.object_points())
        board.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
    for (const auto* v : views) {
        obj.push_back(board);
        std::vector<cv::Point2f> c;
        for (const auto& p : *v) c.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
        img.push_back(std::move(c));
    }
    int flags = 0;
    if (o.distortion == "none") {
        flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
    } else if (o.fix_k3) {
        flags |= cv::CALIB_FIX_K3;
    }
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D = cv::Mat::zeros(1, 5, CV_64F);
    std::vector<cv::Mat> rvecs, tvecs;
    Solve s;
    try {
        cv::Mat sd_intrinsics, sd_extrinsics, view_errors;
        s.model.rms_px = cv::calibrateCamera(
            obj, img, cv::Size(width, height), K, D, rvecs, tvecs, sd_intrinsics, sd_extrinsics, view_errors,
            flags, cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
        if (sd_intrinsics.total() >= 4) {
            for (int k = 0; k < 4; ++k)
                s.model.sigma_px[static_cast<size_t>(k)] = sd_intrinsics.at<double>(k);
        }
    } catch (const cv::Exception& e) {
        return Result<Solve>(Status::error(std::string("calibrateCamera failed: ") + e.what()));
    }
    s.model.width = width;
    s.model.height = height;
    s.model.fx = K.at<double>(0, 0);
    s.model.fy = K.at<double>(1, 1);
    s.model.cx = K.at<double>(0, 2);
    s.model.cy = K.at<double>(1, 2);
    for (int k = 0; k < 5; ++k) s.model.distortion[static_cast<size_t>(k)] = D.at<double>(0, k);
    s.model.views = static_cast<int>(views.size());
    for (size_t v = 0; v < views.size(); ++v) {
        s.poses.push_back(to_isometry(rvecs[v], tvecs[v]));
        const auto proj = project(s.model, s.poses.back(), spec.object_points());
        double ss = 0;
        for (size_t k = 0; k < proj.size(); ++k) ss += (proj[k] - (*views[v])[k]).squaredNorm();
        s.view_rms.push_back(std::sqrt(ss / static_cast<double>(proj.size())));
    }
    return Result<Solve>(std::move(s));
}
}  // namespace

Result<IntrinsicsResult> calibrate_intrinsics(const BoardSpec& spec,
                                              const std::vector<std::vector<Eigen::Vector2d>>& views,
                                              int width, int height, const IntrinsicsOptions& o) {
    using R = Result<IntrinsicsResult>;
    if (Status st = spec.validate(); !st) return R(st);
    if (width <= 0 || height <= 0)
        return R(Status::error("image size " + std::to_string(width) + "x" + std::to_string(height)));
    if (o.distortion != "plumb_bob" && o.distortion != "none")
        return R(Status::error("distortion model '" + o.distortion + "': plumb_bob or none"));
    if (static_cast<int>(views.size()) < o.min_views) {
        return R(Status::error("too few views: " + std::to_string(views.size()) + ", at least " +
                               std::to_string(o.min_views) + " are needed (show the board at more poses)"));
    }
    for (size_t v = 0; v < views.size(); ++v) {
        if (static_cast<int>(views[v].size()) != spec.corner_count()) {
            return R(Status::error("view " + std::to_string(v) + " has " + std::to_string(views[v].size()) +
                                   " corners, the board has " + std::to_string(spec.corner_count())));
        }
        for (const auto& p : views[v]) {
            if (!std::isfinite(p.x()) || !std::isfinite(p.y()))
                return R(Status::error("view " + std::to_string(v) + " has a NaN corner"));
        }
    }
    // Degenerate poses: Zhang needs the board tilted differently between views.
    {
        const CameraModel g = guess_model(width, height, 1.2 * std::max(width, height));
        double tx0 = 1e9, tx1 = -1e9, ty0 = 1e9, ty1 = -1e9;
        for (const auto& v : views) {
            const BoardPose p = board_pose(g, spec, v);
            if (!p.valid) continue;
            const Eigen::Vector2d t = tilt(p.camera_T_board);
            tx0 = std::min(tx0, t.x());
            tx1 = std::max(tx1, t.x());
            ty0 = std::min(ty0, t.y());
            ty1 = std::max(ty1, t.y());
        }
        const double spread = std::max(tx1 - tx0, ty1 - ty0) * 180.0 / M_PI;
        if (!(spread >= o.min_tilt_range_deg)) {
            return R(Status::error("degenerate poses: the board's tilt varies by only " +
                                   std::to_string(static_cast<int>(std::round(spread))) +
                                   " degrees over the views (at least " +
                                   std::to_string(static_cast<int>(o.min_tilt_range_deg)) +
                                   "); tilt it by 10 to 30 degrees about both axes"));
        }
    }
    std::vector<const std::vector<Eigen::Vector2d>*> use;
    for (const auto& v : views) use.push_back(&v);
    auto s = solve(spec, use, width, height, o);
    if (!s) return R(s.status());
    IntrinsicsResult out;
    // Drop views far worse than the median once, then solve again.
    std::vector<double> sorted = s->view_rms;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    std::vector<int> kept;
    for (size_t v = 0; v < views.size(); ++v) {
        if (s->view_rms[v] > o.outlier_view_factor * std::max(median, 0.05)) {
            out.dropped_views.push_back(static_cast<int>(v));
        } else {
            kept.push_back(static_cast<int>(v));
        }
    }
    if (!out.dropped_views.empty() && static_cast<int>(kept.size()) >= o.min_views) {
        use.clear();
        for (int v : kept) use.push_back(&views[static_cast<size_t>(v)]);
        s = solve(spec, use, width, height, o);
        if (!s) return R(s.status());
    } else {
        out.dropped_views.clear();
        kept.resize(views.size());
        std::iota(kept.begin(), kept.end(), 0);
    }
    out.model = s->model;
    out.poses.assign(views.size(), BoardPose{});
    for (size_t k = 0; k < kept.size(); ++k) {
        out.poses[static_cast<size_t>(kept[k])] = BoardPose{true, s->poses[k], s->view_rms[k]};
    }
    const CameraModel& m = out.model;
    bool finite = std::isfinite(m.fx) && std::isfinite(m.fy) && std::isfinite(m.cx) && std::isfinite(m.cy) &&
                  std::isfinite(m.rms_px);
    for (double d : m.distortion) finite = finite && std::isfinite(d);
    if (!finite || m.fx <= 0 || m.fy <= 0)
        return R(
            Status::error("calibration diverged (non-finite or negative focal length): degenerate poses?"));
    if (m.cx < 0 || m.cy < 0 || m.cx >= width || m.cy >= height) {
        return R(Status::error(
            "principal point (" + std::to_string(m.cx) + ", " + std::to_string(m.cy) +
            ") outside the image: degenerate poses; cover more of the image with tilted views"));
    }
    if (std::abs(m.fx / m.fy - 1.0) > 0.2)
        return R(Status::error("fx/fy = " + std::to_string(m.fx / m.fy) + ": degenerate poses"));
    std::ostringstream os;
    os.precision(6);
    os << "fx " << m.fx << " fy " << m.fy << " cx " << m.cx << " cy " << m.cy << " k1 " << m.distortion[0]
       << " k2 " << m.distortion[1] << ", RMS " << m.rms_px << " px over " << m.views << " views";
    os.precision(2);
    os << "; std fx " << m.sigma_px[0] << " cx " << m.sigma_px[2] << " cy " << m.sigma_px[3] << " px";
    if (!out.dropped_views.empty()) os << " (" << out.dropped_views.size() << " outlier views dropped)";
    out.summary = os.str();
    return R(std::move(out));
}

ViewCollector::ViewCollector(BoardSpec spec, int width, int height, CameraModel guess, CollectOptions options)
    : spec_(spec), width_(width), height_(height), model_(guess), options_(options) {}

bool ViewCollector::acceptable(const BoardDetection& d, const BoardDetection& previous,
                               std::string* why) const {
    auto no = [&](const std::string& w) {
        if (why) *why = w;
        return false;
    };
    if (!d.found) return no(d.why_not.empty() ? "no board" : d.why_not);
    if (static_cast<int>(d.corners.size()) != spec_.corner_count()) return no("wrong corner count");
    const double shift = max_corner_shift(d, previous);
    if (!(shift <= options_.still_px)) {
        return no(std::isfinite(shift)
                      ? "board moving (" + std::to_string(shift) + " px since the last frame)"
                      : "waiting for a second frame (stillness)");
    }
    // New: the corners moved enough, or the board's tilt or distance
    // changed enough (a tilt barely moves the corners of a small board).
    const double need = options_.min_view_change * width_;
    const BoardPose pose = board_pose(model_, spec_, d.corners);
    for (size_t i = 0; i < views_.size(); ++i) {
        const auto& v = views_[i];
        double sum = 0;
        for (size_t k = 0; k < v.size(); ++k) sum += (v[k] - d.corners[k]).norm();
        if (sum / static_cast<double>(v.size()) >= need) continue;
        const BoardPose& other = poses_[i];
        if (pose.valid && other.valid) {
            const Eigen::Vector2d dt = tilt(pose.camera_T_board) - tilt(other.camera_T_board);
            const double dz = pose.camera_T_board.translation().z() - other.camera_T_board.translation().z();
            const double z = other.camera_T_board.translation().z();
            if (dt.cwiseAbs().maxCoeff() >= options_.min_tilt_change_rad ||
                std::abs(dz) >= options_.min_depth_change * z)
                continue;
        }
        return no("too close to a view already taken");
    }
    return true;
}

void ViewCollector::keep(const BoardDetection& d) {
    views_.push_back(d.corners);
    poses_.push_back(board_pose(model_, spec_, d.corners));
}

void ViewCollector::set_model(const CameraModel& model) {
    model_ = model;
    for (size_t i = 0; i < views_.size(); ++i) poses_[i] = board_pose(model_, spec_, views_[i]);
}

bool ViewCollector::offer(const BoardDetection& d, const BoardDetection& previous, std::string* why) {
    if (!acceptable(d, previous, why)) return false;
    keep(d);
    return true;
}

ViewStats ViewCollector::stats() const {
    ViewStats s;
    s.views = static_cast<int>(views_.size());
    constexpr int kCx = 8, kCy = 6;
    bool cell[kCy][kCx] = {};
    double tx0 = 1e9, tx1 = -1e9, ty0 = 1e9, ty1 = -1e9, z0 = 1e9, z1 = -1e9;
    for (size_t i = 0; i < views_.size(); ++i) {
        for (const auto& p : views_[i]) {
            const int cx = std::clamp(static_cast<int>(p.x() / width_ * kCx), 0, kCx - 1);
            const int cy = std::clamp(static_cast<int>(p.y() / height_ * kCy), 0, kCy - 1);
            cell[cy][cx] = true;
        }
        const BoardPose& pose = poses_[i];
        if (!pose.valid) continue;
        const Eigen::Vector2d t = tilt(pose.camera_T_board);
        tx0 = std::min(tx0, t.x());
        tx1 = std::max(tx1, t.x());
        ty0 = std::min(ty0, t.y());
        ty1 = std::max(ty1, t.y());
        z0 = std::min(z0, pose.camera_T_board.translation().z());
        z1 = std::max(z1, pose.camera_T_board.translation().z());
    }
    int covered = 0;
    int quadrant[4] = {0, 0, 0, 0};
    for (int y = 0; y < kCy; ++y) {
        for (int x = 0; x < kCx; ++x) {
            covered += cell[y][x];
            quadrant[(y >= kCy / 2) * 2 + (x >= kCx / 2)] += cell[y][x];
        }
    }
    s.coverage = static_cast<double>(covered) / (kCx * kCy);
    if (tx1 >= tx0) {
        s.tilt_x_range_rad = tx1 - tx0;
        s.tilt_y_range_rad = ty1 - ty0;
        s.depth_range_mm = z1 - z0;
    }
    const double deg = 180.0 / M_PI;
    if (s.views < 3) {
        s.advice = "show the whole board to the camera at different poses";
    } else if (s.coverage < std::min(0.5, options_.min_coverage)) {
        static const char* kNames[4] = {"top left", "top right", "bottom left", "bottom right"};
        const int q = static_cast<int>(std::min_element(quadrant, quadrant + 4) - quadrant);
        s.advice = std::string("move the board towards the ") + kNames[q] + " of the image";
    } else if (s.tilt_x_range_rad * deg < 20) {
        s.advice = "tilt the board more about the horizontal axis (+-15 degrees)";
    } else if (s.tilt_y_range_rad * deg < 20) {
        s.advice = "tilt the board more about the vertical axis (+-15 degrees)";
    } else if (s.views < options_.views_wanted || s.coverage < options_.min_coverage) {
        s.advice = "keep going: new poses, tilted, all over the image";
    } else if (!principal_point_determined()) {
        std::ostringstream os;
        os.precision(2);
        os << "the principal point is not determined yet (std "
           << std::max(model_.sigma_px[2], model_.sigma_px[3])
           << " px): tilt the board 30-45 degrees, also near the image's edges";
        s.advice = os.str();
    } else {
        s.advice = "enough views";
    }
    return s;
}

bool ViewCollector::complete() const {
    if (static_cast<int>(views_.size()) < options_.views_wanted) return false;
    const ViewStats s = stats();
    const double deg = M_PI / 180.0;
    return s.coverage >= options_.min_coverage && s.tilt_x_range_rad >= options_.min_tilt_range_deg * deg &&
           s.tilt_y_range_rad >= options_.min_tilt_range_deg * deg && principal_point_determined();
}

bool ViewCollector::principal_point_determined() const {
    if (!(options_.max_principal_sigma_px > 0)) return true;
    const double sx = model_.sigma_px[2], sy = model_.sigma_px[3];
    return sx > 0 && sy > 0 && sx <= options_.max_principal_sigma_px && sy <= options_.max_principal_sigma_px;
}

}  // namespace nirtrack::calibrate
