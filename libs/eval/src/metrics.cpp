#include "nirtrack/eval/metrics.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "nirtrack/geometry/rigid_fit.h"

namespace nirtrack::eval {

double student_t95(size_t dof) {
    // One-sided 95 % quantiles of Student's t (standard tables).
    static const double kTable[] = {0.0,   6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895,
                                    1.860, 1.833, 1.812, 1.796, 1.782, 1.771, 1.761, 1.753,
                                    1.746, 1.740, 1.734, 1.729, 1.725, 1.721, 1.717, 1.714,
                                    1.711, 1.708, 1.706, 1.703, 1.701, 1.699, 1.697};
    if (dof == 0) return 0.0;
    if (dof <= 30) return kTable[dof];
    if (dof <= 40) return 1.697 + (1.684 - 1.697) * (static_cast<double>(dof) - 30.0) / 10.0;
    if (dof <= 60) return 1.684 + (1.671 - 1.684) * (static_cast<double>(dof) - 40.0) / 20.0;
    if (dof <= 120) return 1.671 + (1.658 - 1.671) * (static_cast<double>(dof) - 60.0) / 60.0;
    return 1.645;
}

double percentile(std::vector<double> v, double q) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(std::min<double>(v.size() - 1, std::floor(q * (v.size() - 1) + 0.5)))];
}

ErrorStats error_stats(const std::vector<double>& e) {
    ErrorStats s;
    s.n = e.size();
    if (e.empty()) return s;
    double sum = 0.0, sq = 0.0;
    for (double v : e) {
        sum += v;
        sq += v * v;
        s.max = std::max(s.max, v);
    }
    const double n = static_cast<double>(e.size());
    s.mean = sum / n;
    s.rmse = std::sqrt(sq / n);
    if (e.size() > 1) {
        double var = 0.0;
        for (double v : e) var += (v - s.mean) * (v - s.mean);
        s.std = std::sqrt(var / (n - 1.0));
    }
    s.ci95 = s.mean + student_t95(e.size() - 1) * s.std / std::sqrt(n);
    return s;
}

const Sample& closest_in_time(const Trajectory& ref, int64_t t) {
    auto it =
        std::lower_bound(ref.begin(), ref.end(), t, [](const Sample& s, int64_t v) { return s.t_ns < v; });
    if (it == ref.end()) return ref.back();
    if (it == ref.begin()) return *it;
    const auto prev = it - 1;
    return (t - prev->t_ns) <= (it->t_ns - t) ? *prev : *it;
}

Eigen::Vector3d closest_on_path(const Trajectory& ref, const Eigen::Vector3d& p) {
    if (ref.size() == 1) return ref.front().p;
    Eigen::Vector3d best = ref.front().p;
    double best_d2 = (p - best).squaredNorm();
    for (size_t i = 0; i + 1 < ref.size(); ++i) {
        const Eigen::Vector3d a = ref[i].p, ab = ref[i + 1].p - a;
        const double len2 = ab.squaredNorm();
        const double u = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        const Eigen::Vector3d q = a + u * ab;
        const double d2 = (p - q).squaredNorm();
        if (d2 < best_d2) {
            best_d2 = d2;
            best = q;
        }
    }
    return best;
}

namespace {

// Principal extents (standard deviations along the principal axes), largest first.
Eigen::Vector3d principal_extents(const std::vector<Eigen::Vector3d>& pts) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pts) c += p;
    c /= static_cast<double>(pts.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
    cov /= static_cast<double>(pts.size());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
    return {ev(2), ev(1), ev(0)};
}

double spread_mm(const std::vector<Eigen::Vector3d>& pts) {
    Eigen::Vector3d lo = pts.front(), hi = pts.front();
    for (const auto& p : pts) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    return (hi - lo).norm();
}

}  // namespace

Result<Alignment> align_to_reference(const Trajectory& measured, const Trajectory& reference,
                                     const AlignOptions& o) {
    if (measured.size() < 3)
        return Result<Alignment>::error("too few measured samples to align (" +
                                        std::to_string(measured.size()) + ")");
    if (reference.size() < 2)
        return Result<Alignment>::error("too few reference samples (" + std::to_string(reference.size()) +
                                        ")");
    std::vector<Eigen::Vector3d> src, dst;
    for (const Sample& s : measured) {
        if (s.t_ns < reference.front().t_ns || s.t_ns > reference.back().t_ns) continue;
        src.push_back(s.p);
        dst.push_back(closest_in_time(reference, s.t_ns).p);
    }
    if (src.size() < 3)
        return Result<Alignment>::error("the measured and reference trajectories hardly overlap in time (" +
                                        std::to_string(src.size()) + " common samples)");
    Alignment out;
    // Whether the path moves is the reference's to say: the measured spread of a static tool
    // is its noise, and a rotation fitted to noise would hide part of it.
    const double spread = spread_mm(dst);
    const Eigen::Vector3d ext = principal_extents(dst);
    const bool collinear = ext(1) < o.collinear_ratio * ext(0);
    if (spread < o.static_spread_mm || (collinear && o.same_frame)) {
        // A static trajectory has no shape to align rotation with: centroids only.
        Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < src.size(); ++i) {
            cs += src[i];
            cd += dst[i];
        }
        Eigen::Vector3d shift = (cd - cs) / static_cast<double>(src.size());
        if (collinear && spread >= o.static_spread_mm && o.keep_along_line) {
            // Along the line, an offset and a lag look the same: keep that component (so lag is
            // still measured) and remove only the offset across the line.
            Eigen::Vector3d mean = Eigen::Vector3d::Zero();
            for (const auto& p : dst) mean += p;
            mean /= static_cast<double>(dst.size());
            Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
            for (const auto& p : dst) cov += (p - mean) * (p - mean).transpose();
            const Eigen::Vector3d axis =
                Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(2);
            shift -= axis * axis.dot(shift);
        }
        out.reference_T_measured = Eigen::Isometry3d::Identity();
        out.reference_T_measured.translation() = shift;
        out.translation_only = true;
        out.method =
            collinear && spread >= o.static_spread_mm
                ? (o.keep_along_line ? "translation across the line" : "translation (path along a line)")
                : "translation";
    } else {
        const geometry::RigidFit fit = geometry::fit_rigid(src, dst);
        if (!fit.valid) return Result<Alignment>::error("rigid alignment: " + fit.why_invalid);
        out.reference_T_measured = fit.pose;
        out.method = "umeyama";
    }
    double sq = 0.0;
    for (size_t i = 0; i < src.size(); ++i) sq += (out.reference_T_measured * src[i] - dst[i]).squaredNorm();
    out.rough_rms_mm = std::sqrt(sq / static_cast<double>(src.size()));
    if (o.icp && !out.translation_only && !collinear) {
        std::vector<Eigen::Vector3d> target;
        target.reserve(reference.size());
        for (const Sample& s : reference) target.push_back(s.p);
        double fitness = 0.0;
        bool converged = false;
        auto refined = icp_refine(src, target, out.reference_T_measured, o, &fitness, &converged);
        if (!refined) return Result<Alignment>(refined.status());
        out.reference_T_measured = refined.value();
        out.icp_rms_mm = fitness;
        out.icp_converged = converged;
        out.method = "umeyama+icp";
    }
    return out;
}

double reference_noise_mm(const Trajectory& ref) {
    // dt2 p[k-1] - (dt1 + dt2) p[k] + dt1 p[k+1] is 0 for a motion at constant
    // velocity, however the samples are spaced; divided by the norm of its
    // coefficients it has the variance of white noise (even spacing: the
    // second difference / sqrt(6)).
    std::vector<double> d[3];
    for (size_t k = 1; k + 1 < ref.size(); ++k) {
        const double dt1 = static_cast<double>(ref[k].t_ns - ref[k - 1].t_ns);
        const double dt2 = static_cast<double>(ref[k + 1].t_ns - ref[k].t_ns);
        if (dt1 <= 0 || dt2 <= 0) continue;
        const double norm = std::sqrt(dt1 * dt1 + (dt1 + dt2) * (dt1 + dt2) + dt2 * dt2);
        const Eigen::Vector3d dd = (dt2 * ref[k - 1].p - (dt1 + dt2) * ref[k].p + dt1 * ref[k + 1].p) / norm;
        for (int a = 0; a < 3; ++a) d[a].push_back(dd[a]);
    }
    if (d[0].size() < 10) return 0.0;
    const auto median = [](std::vector<double> v) {
        const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
        std::nth_element(v.begin(), mid, v.end());
        return *mid;
    };
    double var = 0.0;
    for (auto& axis : d) {
        const double m = median(axis);
        std::vector<double> dev(axis.size());
        for (size_t i = 0; i < axis.size(); ++i) dev[i] = std::abs(axis[i] - m);
        const double sigma = 1.4826 * median(dev);
        var += sigma * sigma;
    }
    return std::sqrt(var);
}

Result<TrajectoryErrors> evaluate(const Trajectory& measured, const Trajectory& reference,
                                  const AlignOptions& o, int64_t max_gap_ns,
                                  const Eigen::Matrix3d& components_R_measured) {
    auto al = align_to_reference(measured, reference, o);
    if (!al) return Result<TrajectoryErrors>(al.status());
    TrajectoryErrors out;
    out.alignment = al.value();
    const Eigen::Isometry3d& T = out.alignment.reference_T_measured;
    const Eigen::Matrix3d Rt = components_R_measured * T.rotation().transpose();
    std::vector<double> norm, ex, ey, ez, spatial;
    double sampling_sq = 0.0;
    for (const Sample& s : measured) {
        if (s.t_ns < reference.front().t_ns - max_gap_ns || s.t_ns > reference.back().t_ns + max_gap_ns)
            continue;
        const Sample& r = closest_in_time(reference, s.t_ns);
        if (std::llabs(r.t_ns - s.t_ns) > max_gap_ns) continue;
        {
            // The path's velocity at r over +-5 samples (noise averages out), times the time offset.
            const size_t i = static_cast<size_t>(&r - reference.data());
            const size_t a = i >= 5 ? i - 5 : 0, b = std::min(reference.size() - 1, i + 5);
            const double span_s = static_cast<double>(reference[b].t_ns - reference[a].t_ns) * 1e-9;
            if (span_s > 0) {
                const Eigen::Vector3d v = (reference[b].p - reference[a].p) / span_s;
                sampling_sq += (v * (static_cast<double>(r.t_ns - s.t_ns) * 1e-9)).squaredNorm();
            }
        }
        const Eigen::Vector3d p = T * s.p;
        const Eigen::Vector3d e = Rt * (p - r.p);  // in the measured (camera) frame
        norm.push_back(e.norm());
        ex.push_back(std::abs(e.x()));
        ey.push_back(std::abs(e.y()));
        ez.push_back(std::abs(e.z()));
        spatial.push_back((p - closest_on_path(reference, p)).norm());
    }
    if (norm.empty())
        return Result<TrajectoryErrors>::error("no measured sample within the reference's time span");
    out.samples = norm.size();
    out.floor.noise_mm = reference_noise_mm(reference);
    out.floor.sampling_mm = std::sqrt(sampling_sq / static_cast<double>(norm.size()));
    out.floor.floor_mm = std::hypot(out.floor.noise_mm, out.floor.sampling_mm);
    out.norm = error_stats(norm);
    out.x = error_stats(ex);
    out.y = error_stats(ey);
    out.z = error_stats(ez);
    out.spatial = error_stats(spatial);
    return out;
}

}  // namespace nirtrack::eval
