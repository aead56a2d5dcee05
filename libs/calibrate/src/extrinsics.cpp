#include "nirtrack/calibrate/extrinsics.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "nirtrack/calibrate/cv_convert.h"
#include "nirtrack/geometry/rigid_fit.h"

namespace nirtrack::calibrate {

namespace {
double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c);
}
}  // namespace

Result<RegistrationResult> register_cameras(const BoardSpec& spec, const CameraModel& a, const CameraModel& b,
                                            const std::vector<ViewPair>& views, int min_views) {
    using R = Result<RegistrationResult>;
    if (static_cast<int>(views.size()) < min_views) {
        return R(Status::error("too few simultaneous views: " + std::to_string(views.size()) + ", at least " +
                               std::to_string(min_views) +
                               " are needed (both cameras must see the whole board at the same time)"));
    }
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> ia, ib;
    std::vector<cv::Point3f> board;
    for (const auto& p : spec.object_points())
        board.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
    RegistrationResult out;
    std::vector<Eigen::Isometry3d> single;
    for (const auto& v : views) {
        if (static_cast<int>(v.a.size()) != spec.corner_count() ||
            static_cast<int>(v.b.size()) != spec.corner_count()) {
            return R(Status::error("a view pair does not have " + std::to_string(spec.corner_count()) +
                                   " corners in both cameras"));
        }
        const BoardPose pa = board_pose(a, spec, v.a), pb = board_pose(b, spec, v.b);
        if (!pa.valid || !pb.valid) continue;
        obj.push_back(board);
        std::vector<cv::Point2f> ca, cb;
        for (const auto& p : v.a) ca.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
        for (const auto& p : v.b) cb.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
        ia.push_back(std::move(ca));
        ib.push_back(std::move(cb));
        out.a_T_board.push_back(pa.camera_T_board);
        single.push_back(pa.camera_T_board * pb.camera_T_board.inverse());
    }
    if (static_cast<int>(obj.size()) < min_views) {
        return R(Status::error("only " + std::to_string(obj.size()) +
                               " view pairs give a board pose in both cameras (" + std::to_string(min_views) +
                               " needed)"));
    }
    cv::Mat Ka = camera_matrix(a), Da = distortion(a), Kb = camera_matrix(b), Db = distortion(b);
    cv::Mat Rm, T, E, F;
    try {
        out.reprojection_rms_px = cv::stereoCalibrate(
            obj, ia, ib, Ka, Da, Kb, Db, cv::Size(a.width, a.height), Rm, T, E, F, cv::CALIB_FIX_INTRINSIC,
            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
    } catch (const cv::Exception& e) {
        return R(Status::error(std::string("stereoCalibrate failed: ") + e.what()));
    }
    Eigen::Isometry3d b_T_a = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) b_T_a.linear()(r, c) = Rm.at<double>(r, c);
        b_T_a.translation()(r) = T.at<double>(r);
    }
    out.a_T_b = b_T_a.inverse();
    if (!out.a_T_b.matrix().allFinite())
        return R(Status::error("registration diverged (non-finite transform)"));
    double st = 0, sr = 0;
    for (const auto& s : single) {
        st += (s.translation() - out.a_T_b.translation()).squaredNorm();
        const double ang = angle_between(s.linear(), out.a_T_b.linear());
        sr += ang * ang;
    }
    out.views = static_cast<int>(single.size());
    out.residual_rms_mm = std::sqrt(st / out.views);
    out.residual_rms_rad = std::sqrt(sr / out.views);
    std::ostringstream os;
    os.precision(4);
    os << "t = (" << out.a_T_b.translation().transpose() << ") mm over " << out.views
       << " views; reprojection RMS " << out.reprojection_rms_px << " px; single-view spread "
       << out.residual_rms_mm << " mm, " << out.residual_rms_rad * 180.0 / M_PI << " deg";
    out.summary = os.str();
    return R(std::move(out));
}

// ---------------------------------------------------------------- metric model

namespace {
// Least squares of z - z(v; alpha, beta, gamma) by Gauss-Newton from `p`
// (in v the residuals near the camera dominate and the fit wanders off on
// noisy samples; in z every millimetre counts the same, which is what the
// model is judged by).
void refine_metric(const std::vector<MetricSample>& s, Eigen::Vector3d& p) {
    for (int it = 0; it < 30; ++it) {
        Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
        Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < s.size(); ++i) {
            const double v = s[i].v, den = p.z() * v + 1.0;
            if (std::abs(den) < 1e-12) continue;
            const double num = p.x() * v + p.y();
            const double r = s[i].z_mm - num / den;
            const Eigen::Vector3d J(v / den, 1.0 / den, -num * v / (den * den));
            JtJ += J * J.transpose();
            Jtr += J * r;
        }
        const Eigen::Vector3d step = JtJ.ldlt().solve(Jtr);
        if (!step.allFinite()) break;
        p += step;
        if (step.norm() < 1e-12 * (1.0 + p.norm())) break;
    }
}
}  // namespace

Result<MetricModel> fit_metric_model(const std::vector<MetricSample>& samples, const MetricModel& nominal,
                                     const MetricFitOptions& o) {
    using R = Result<MetricModel>;
    std::vector<MetricSample> s;
    s.reserve(samples.size());
    const bool ranged = o.z_max_mm > o.z_min_mm;
    for (const auto& m : samples) {
        if (!std::isfinite(m.v) || !std::isfinite(m.z_mm) || !(m.z_mm > 0)) continue;
        if (ranged && (m.z_mm < o.z_min_mm || m.z_mm > o.z_max_mm)) continue;
        s.push_back(m);
    }
    if (static_cast<int>(s.size()) < o.min_samples) {
        char within[64] = "";
        if (ranged) std::snprintf(within, sizeof within, " within z %.1f..%.1f mm", o.z_min_mm, o.z_max_mm);
        return R(Status::error(std::string("too few depth samples on the board") + within + ": " +
                               std::to_string(s.size()) + " (at least " + std::to_string(o.min_samples) +
                               "); is the depth service running and the board in its volume?"));
    }
    double zmin = 1e300, zmax = -1e300;
    for (const auto& m : s) {
        zmin = std::min(zmin, m.z_mm);
        zmax = std::max(zmax, m.z_mm);
    }
    if (zmax - zmin < o.min_z_span_mm) {
        return R(Status::error("board depths span only " + std::to_string(zmax - zmin) + " mm (at least " +
                               std::to_string(o.min_z_span_mm) + "): show the board nearer and farther"));
    }
    // The median virtual depth per 1 mm depth bin (a board view gives
    // thousands of noisy samples per bin), paired with the median depth of
    // the same samples (board views sit at discrete depths, so a bin's
    // samples can lie anywhere in it: its centre was up to 0.5 mm off), bins
    // whose median strays more than max_bin_deviation from the nominal model
    // dropped (the matching saturates near the end of its search range), then
    // the rational model fitted to the bin medians.
    std::map<int, std::pair<std::vector<double>, std::vector<double>>> bins;
    for (const auto& m : s) {
        auto& b = bins[static_cast<int>(std::floor(m.z_mm))];
        b.first.push_back(m.v);
        b.second.push_back(m.z_mm);
    }
    const auto median = [](std::vector<double>& x) {
        std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
        return x[x.size() / 2];
    };
    std::vector<MetricSample> med;
    int dropped = 0;
    for (auto& [k, b] : bins) {
        auto& [vs, zs] = b;
        if (static_cast<int>(vs.size()) < o.min_bin_samples) continue;
        const double vm = median(vs), z = median(zs);
        const double vn = nominal.v(z);
        if (!(std::abs(vm - vn) <= o.max_bin_deviation * std::abs(vn))) {
            ++dropped;
            continue;
        }
        med.push_back({vm, z});
    }
    if (static_cast<int>(med.size()) < 5) {
        return R(Status::error("too few depth bins agree with the nominal model (" +
                               std::to_string(med.size()) + " of " + std::to_string(bins.size()) +
                               "): is the description right, or the board out of the depth range?"));
    }
    Eigen::Vector3d p(nominal.alpha, nominal.beta, nominal.gamma);
    refine_metric(med, p);
    MetricModel m;
    m.alpha = p.x();
    m.beta = p.y();
    m.gamma = p.z();
    m.z_min_mm = 1e300;
    m.z_max_mm = -1e300;
    double ss = 0;
    for (const auto& b : med) {
        m.z_min_mm = std::min(m.z_min_mm, std::floor(b.z_mm));  // the edges of the bins fitted
        m.z_max_mm = std::max(m.z_max_mm, std::floor(b.z_mm) + 1.0);
        const double e = m.z(b.v) - b.z_mm;
        ss += e * e;
    }
    m.rms_mm = std::sqrt(ss / static_cast<double>(med.size()));
    m.samples = static_cast<int>(s.size());
    m.outliers = dropped;
    if (!p.allFinite() || m.z_max_mm - m.z_min_mm < o.min_z_span_mm) {
        return R(Status::error("metric model: the usable depths span only " +
                               std::to_string(m.z_max_mm - m.z_min_mm) + " mm"));
    }
    // Monotonic, no pole over the range.
    const double v0 = m.v(m.z_min_mm), v1 = m.v(m.z_max_mm);
    if (!std::isfinite(v0) || !std::isfinite(v1) || (m.gamma * v0 + 1.0) * (m.gamma * v1 + 1.0) <= 0) {
        return R(Status::error("metric model has a pole inside the fitted range: samples inconsistent"));
    }
    return R(m);
}

std::vector<MetricSample> board_depth_samples(const DepthGrid& g, const Eigen::Isometry3d& camera_T_board,
                                              const BoardSpec& spec, double margin_mm,
                                              double min_confidence) {
    std::vector<MetricSample> out;
    if (!g.virtual_depth || g.width <= 0 || g.height <= 0 || !(g.fx > 0) || !(g.fy > 0)) return out;
    const Eigen::Vector3d n = camera_T_board.linear().col(2), t = camera_T_board.translation();
    const double hx = 0.5 * (spec.cols - 1) * spec.square_mm - margin_mm,
                 hy = 0.5 * (spec.rows - 1) * spec.square_mm - margin_mm;
    const Eigen::Isometry3d board_T_camera = camera_T_board.inverse();
    for (int y = 0; y < g.height; ++y) {
        for (int x = 0; x < g.width; ++x) {
            const size_t i = static_cast<size_t>(y) * g.width + x;
            const float v = g.virtual_depth[i];
            if (!std::isfinite(v)) continue;
            if (g.confidence && g.confidence[i] < min_confidence) continue;
            const Eigen::Vector3d d((x - g.cx) / g.fx, (y - g.cy) / g.fy, 1.0);
            const double den = n.dot(d);
            if (std::abs(den) < 1e-9) continue;
            const Eigen::Vector3d p = d * (n.dot(t) / den);
            const Eigen::Vector3d q = board_T_camera * p;
            if (std::abs(q.x()) > hx || std::abs(q.y()) > hy) continue;
            const double ex = std::abs(std::remainder(q.x() - spec.corner(0, 0).x(), spec.square_mm));
            const double ey = std::abs(std::remainder(q.y() - spec.corner(0, 0).y(), spec.square_mm));
            out.push_back(
                {v, p.z(), g.confidence ? g.confidence[i] : 1.0f, static_cast<float>(std::min(ex, ey))});
        }
    }
    return out;
}

// ---------------------------------------------------------------- robot to camera

Result<RobotRegistrationResult> register_robot(const std::vector<PointPair>& pairs, const CameraModel* camera,
                                               int min_pairs) {
    using R = Result<RobotRegistrationResult>;
    std::vector<const PointPair*> use;
    for (const auto& p : pairs) {
        if (p.camera_mm.allFinite() && p.base_mm.allFinite()) use.push_back(&p);
    }
    if (static_cast<int>(use.size()) < min_pairs) {
        return R(Status::error("too few marker/robot pairs: " + std::to_string(use.size()) + " (at least " +
                               std::to_string(min_pairs) +
                               "); are the tracker and the robot pose topic running, with 3D markers?"));
    }
    Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(use.size())),
        dst(3, static_cast<Eigen::Index>(use.size()));
    for (size_t k = 0; k < use.size(); ++k) {
        src.col(static_cast<Eigen::Index>(k)) = use[k]->camera_mm;
        dst.col(static_cast<Eigen::Index>(k)) = use[k]->base_mm;
    }
    const Eigen::Matrix3Xd centred = src.colwise() - src.rowwise().mean();
    const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred, Eigen::ComputeThinU);
    const Eigen::Vector3d sv = svd.singularValues() / std::sqrt(static_cast<double>(use.size()));
    if (!(sv(1) > 5.0)) {
        return R(
            Status::error("degenerate robot poses: the marker positions are (nearly) collinear (spread " +
                          std::to_string(sv(0)) + " x " + std::to_string(sv(1)) +
                          " mm); move the fixture over an area, not along a line"));
    }
    RobotRegistrationResult out;
    out.pairs = static_cast<int>(use.size());
    std::vector<Eigen::Vector3d> camera_mm, base_mm;
    for (const auto* p : use) {
        camera_mm.push_back(p->camera_mm);
        base_mm.push_back(p->base_mm);
    }
    const geometry::RigidFit fit = geometry::fit_rigid(camera_mm, base_mm);
    if (!fit.valid) return R(Status::error("robot registration: " + fit.why_invalid));
    out.umeyama_base_T_camera = fit.pose;
    auto rms3d = [&](const Eigen::Isometry3d& T) {
        double ss = 0;
        for (const auto* p : use) ss += (T * p->camera_mm - p->base_mm).squaredNorm();
        return std::sqrt(ss / static_cast<double>(use.size()));
    };
    out.umeyama_rms_mm = rms3d(out.umeyama_base_T_camera);
    out.base_T_camera = out.umeyama_base_T_camera;
    if (camera) {
        std::vector<Eigen::Vector3d> obj;
        std::vector<Eigen::Vector2d> img;
        for (const auto* p : use) {
            if (!p->has_pixel) continue;
            obj.push_back(p->base_mm);
            img.push_back(p->pixel);
        }
        if (static_cast<int>(obj.size()) >= min_pairs) {
            cv::Mat rvec, tvec;
            to_rvec_tvec(out.umeyama_base_T_camera.inverse(), rvec, tvec);
            try {
                const auto o3 = to_cv(obj);
                const auto i2 = to_cv(img);
                cv::solvePnPRefineLM(
                    o3, i2, camera_matrix(*camera), distortion(*camera), rvec, tvec,
                    cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-12));
                const Eigen::Isometry3d camera_T_base = to_isometry(rvec, tvec);
                const auto proj = project(*camera, camera_T_base, obj);
                double ss = 0;
                for (size_t k = 0; k < proj.size(); ++k) ss += (proj[k] - img[k]).squaredNorm();
                out.reprojection_rms_px = std::sqrt(ss / static_cast<double>(proj.size()));
                if (camera_T_base.matrix().allFinite()) {
                    out.base_T_camera = camera_T_base.inverse();
                    out.refined = true;
                }
            } catch (const cv::Exception&) {
                out.refined = false;
            }
        }
    }
    out.residual_rms_mm = rms3d(out.base_T_camera);
    std::ostringstream os;
    os.precision(4);
    os << "t = (" << out.base_T_camera.translation().transpose() << ") mm from " << out.pairs
       << " marker positions; Umeyama 3D RMS " << out.umeyama_rms_mm << " mm";
    if (out.refined) {
        os << "; refined by reprojection: " << out.reprojection_rms_px << " px, moved "
           << (out.base_T_camera.translation() - out.umeyama_base_T_camera.translation()).norm()
           << " mm, 3D RMS " << out.residual_rms_mm << " mm";
    }
    out.summary = os.str();
    return R(std::move(out));
}

namespace {
// The tracked marker nearest `predicted`, within max_mm (-1: none); its distance in `distance`.
int nearest_marker(const std::vector<Eigen::Vector3d>& markers, const Eigen::Vector3d& predicted,
                   double max_mm, double& distance) {
    int best = -1;
    distance = max_mm;
    for (size_t k = 0; k < markers.size(); ++k) {
        const double d = (markers[k] - predicted).norm();
        if (d < distance) {
            distance = d;
            best = static_cast<int>(k);
        }
    }
    return best;
}
double rotation_angle_deg(const Eigen::Matrix3d& R) {
    return Eigen::AngleAxisd(R).angle() * 180.0 / 3.14159265358979323846;
}
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    return svd.matrixU() * D * svd.matrixV().transpose();
}
}  // namespace

Result<RobotRegistrationResult> register_robot_fixture(const std::vector<FixtureSample>& samples,
                                                       const std::vector<Eigen::Vector3d>& layout,
                                                       const CameraModel* camera, double max_match_mm,
                                                       int min_pairs) {
    using R = Result<RobotRegistrationResult>;
    if (layout.empty()) return R(Status::error("the fixture layout has no markers"));
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& m : layout) c += m;
    c /= static_cast<double>(layout.size());
    std::vector<PointPair> centres;
    for (const auto& s : samples) centres.push_back({s.centroid_camera_mm, s.base_T_tool * c, {0, 0}, false});
    auto coarse = register_robot(centres, nullptr, min_pairs);
    if (!coarse) return R(Status::error("fixture centres: " + coarse.message()));
    const Eigen::Isometry3d camera_T_base = coarse->base_T_camera.inverse();
    std::vector<PointPair> pairs;
    for (const auto& s : samples) {
        for (const auto& m : layout) {
            const Eigen::Vector3d predicted = camera_T_base * (s.base_T_tool * m);
            double best_d = 0;
            const int best = nearest_marker(s.markers_camera_mm, predicted, max_match_mm, best_d);
            if (best < 0) continue;
            PointPair p;
            p.camera_mm = s.markers_camera_mm[static_cast<size_t>(best)];
            p.base_mm = s.base_T_tool * m;
            if (static_cast<size_t>(best) < s.markers_pixel.size()) {
                p.pixel = s.markers_pixel[static_cast<size_t>(best)];
                p.has_pixel = true;
            }
            pairs.push_back(p);
        }
    }
    auto fine = register_robot(pairs, camera, min_pairs);
    if (!fine) return R(Status::error("fixture markers: " + fine.message()));
    fine->summary = "centres: Umeyama 3D RMS " + std::to_string(coarse->umeyama_rms_mm) + " mm over " +
                    std::to_string(coarse->pairs) + " poses; markers: " + fine->summary;
    return fine;
}

Result<HandEyeResult> register_robot_hand_eye(const std::vector<FixtureSample>& samples,
                                              const std::vector<Eigen::Vector3d>& layout,
                                              double min_rotation_deg, double max_match_mm, int min_pairs) {
    using R = Result<HandEyeResult>;
    if (layout.empty()) return R(Status::error("the fixture layout has no markers"));
    std::vector<const FixtureSample*> posed;
    for (const auto& s : samples) {
        if (!s.has_pose) continue;
        const auto finite = [](const Eigen::Isometry3d& p) {
            return p.linear().allFinite() && p.translation().allFinite();
        };
        if (!finite(s.base_T_tool) || !finite(s.camera_T_fixture))
            return R(Status::error("a fixture sample has a non-finite pose"));
        posed.push_back(&s);
    }
    HandEyeResult out;
    out.poses = static_cast<int>(posed.size());
    for (size_t i = 0; i < posed.size(); ++i)
        for (size_t j = i + 1; j < posed.size(); ++j)
            out.rotation_span_deg = std::max(out.rotation_span_deg,
                                             rotation_angle_deg(posed[i]->base_T_tool.linear().transpose() *
                                                                posed[j]->base_T_tool.linear()));
    if (posed.size() < 3 || out.rotation_span_deg < min_rotation_deg) {
        auto y = register_robot_fixture(samples, layout, nullptr, max_match_mm, min_pairs);
        if (!y) return R(y.status());
        out.base_T_camera = y->base_T_camera;
        out.residual_rms_mm = y->residual_rms_mm;
        out.pairs = y->pairs;
        out.summary = "flange_T_fixture not estimated: the poses rotate at most " +
                      std::to_string(out.rotation_span_deg) + " deg (fewer than " +
                      std::to_string(min_rotation_deg) + "; turn the fixture about two axes); " + y->summary;
        return R(std::move(out));
    }
    // 1. A_i X = Y B_i, from pairs (i, j) a third of the run apart (and neighbours' rotations skipped
    //    below 5 degrees: their axes are noise).
    const size_t n = posed.size();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    std::vector<std::pair<size_t, size_t>> pairs_ij;
    for (size_t step : {std::max<size_t>(1, n / 3), std::max<size_t>(1, n / 5), std::max<size_t>(1, n / 7)})
        for (size_t i = 0; i + step < n; ++i) pairs_ij.emplace_back(i, i + step);
    std::vector<std::pair<size_t, size_t>> used;
    for (const auto& [i, j] : pairs_ij) {
        const Eigen::Isometry3d Aij = posed[i]->base_T_tool.inverse() * posed[j]->base_T_tool;
        const Eigen::Isometry3d Bij = posed[i]->camera_T_fixture.inverse() * posed[j]->camera_T_fixture;
        if (rotation_angle_deg(Aij.linear()) < 5.0) continue;
        const Eigen::AngleAxisd a(Aij.linear()), b(Bij.linear());
        H += (b.angle() * b.axis()) * (a.angle() * a.axis()).transpose();
        used.emplace_back(i, j);
    }
    if (used.size() < 2) return R(Status::error("too few pose pairs rotate by 5 degrees or more"));
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = svd.matrixV() * D * svd.matrixU().transpose();
    Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (const auto& [i, j] : used) {
        const Eigen::Isometry3d Aij = posed[i]->base_T_tool.inverse() * posed[j]->base_T_tool;
        const Eigen::Isometry3d Bij = posed[i]->camera_T_fixture.inverse() * posed[j]->camera_T_fixture;
        const Eigen::Matrix3d C = Aij.linear() - Eigen::Matrix3d::Identity();
        N += C.transpose() * C;
        rhs += C.transpose() * (X.linear() * Bij.translation() - Aij.translation());
    }
    X.translation() = N.ldlt().solve(rhs);
    Eigen::Matrix3d rotations = Eigen::Matrix3d::Zero();
    Eigen::Vector3d translations = Eigen::Vector3d::Zero();
    for (const FixtureSample* s : posed) {
        const Eigen::Isometry3d Yi = s->base_T_tool * X * s->camera_T_fixture.inverse();
        rotations += Yi.linear();
        translations += Yi.translation();
    }
    Eigen::Isometry3d Y = Eigen::Isometry3d::Identity();
    Y.linear() = nearest_rotation(rotations);
    Y.translation() = translations / static_cast<double>(n);
    if (!X.linear().allFinite() || !X.translation().allFinite() || !Y.linear().allFinite() ||
        !Y.translation().allFinite())
        return R(Status::error("the hand-eye equations have no solution (degenerate poses)"));
    // 2. Refined on the markers: pair, then Y given X and X given Y (each a rigid fit), until the
    //    residual settles.
    struct Pair {
        const FixtureSample* sample;
        Eigen::Vector3d layout, camera;
    };
    double rms = 0;
    int count = 0;
    for (int iteration = 0; iteration < 50; ++iteration) {
        std::vector<Pair> pairs;
        const Eigen::Isometry3d camera_T_base = Y.inverse();
        double sq = 0;
        for (const FixtureSample* s : posed) {
            for (const auto& m : layout) {
                const Eigen::Vector3d predicted = camera_T_base * (s->base_T_tool * (X * m));
                double best_d = 0;
                const int best = nearest_marker(s->markers_camera_mm, predicted, max_match_mm, best_d);
                if (best < 0) continue;
                pairs.push_back({s, m, s->markers_camera_mm[static_cast<size_t>(best)]});
                sq += best_d * best_d;
            }
        }
        count = static_cast<int>(pairs.size());
        if (count < min_pairs)
            return R(Status::error("only " + std::to_string(count) + " tracked markers lie within " +
                                   std::to_string(max_match_mm) +
                                   " mm of where the hand-eye solution puts them (" +
                                   std::to_string(min_pairs) + " needed)"));
        const double previous = rms;
        rms = std::sqrt(sq / count);
        if (iteration > 0 && std::abs(previous - rms) < 1e-7) break;
        std::vector<Eigen::Vector3d> base_pts, camera_pts;
        for (const Pair& q : pairs) {
            base_pts.push_back(q.sample->base_T_tool * (X * q.layout));
            camera_pts.push_back(q.camera);
        }
        const geometry::RigidFit y = geometry::fit_rigid(base_pts, camera_pts);  // camera_T_base
        if (!y.valid) return R(Status::error("base_T_camera: " + y.why_invalid));
        Y = y.pose.inverse();
        std::vector<Eigen::Vector3d> model, in_flange;
        for (const Pair& q : pairs) {
            model.push_back(q.layout);
            in_flange.push_back(q.sample->base_T_tool.inverse() * (Y * q.camera));
        }
        const geometry::RigidFit x = geometry::fit_rigid(model, in_flange);  // flange_T_fixture
        if (!x.valid) return R(Status::error("flange_T_fixture: " + x.why_invalid));
        X = x.pose;
    }
    out.summary = "hand-eye over " + std::to_string(n) + " poses (rotating " +
                  std::to_string(out.rotation_span_deg) + " deg at most): " + std::to_string(count) +
                  " markers, 3D RMS " + std::to_string(rms) + " mm";
    out.base_T_camera = Y;
    out.flange_T_fixture = X;
    out.offset_estimated = true;
    out.residual_rms_mm = rms;
    out.pairs = count;
    return R(std::move(out));
}

}  // namespace nirtrack::calibrate
