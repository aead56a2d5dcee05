#include "nirtrack/geometry/rigid_fit.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace nirtrack::geometry {

RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& measured,
                   const std::vector<double>& weights) {
    RigidFit fit;
    if (model.size() != measured.size() || (!weights.empty() && weights.size() != model.size())) {
        fit.why_invalid = "model, measured and weights differ in size";
        return fit;
    }
    const size_t n = model.size();
    fit.points = static_cast<int>(n);
    const bool weighted = !weights.empty();
    size_t with_weight = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!weighted || weights[i] > 0) ++with_weight;
    }
    if (with_weight < 3) {
        fit.why_invalid = "fewer than 3 markers";
        return fit;
    }
    Eigen::Matrix3Xd a(3, n), b(3, n);
    Eigen::VectorXd w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(n));
    for (size_t i = 0; i < n; ++i) {
        if (!measured[i].allFinite() || !model[i].allFinite()) {
            fit.why_invalid = "non-finite marker position";
            return fit;
        }
        if (weighted) {
            if (!std::isfinite(weights[i]) || weights[i] < 0) {
                fit.why_invalid = "weight not finite or negative";
                return fit;
            }
            w(static_cast<Eigen::Index>(i)) = weights[i];
        }
        a.col(static_cast<Eigen::Index>(i)) = model[i];
        b.col(static_cast<Eigen::Index>(i)) = measured[i];
    }
    Eigen::Vector3d ca, cb;
    if (weighted) {
        ca = a * w / w.sum();
        cb = b * w / w.sum();
    } else {
        ca = a.rowwise().mean();
        cb = b.rowwise().mean();
    }
    Eigen::Matrix3Xd da = a.colwise() - ca, db = b.colwise() - cb;
    if (weighted) {
        const Eigen::VectorXd sw = w.cwiseSqrt();
        da = da * sw.asDiagonal();
        db = db * sw.asDiagonal();
    }
    // Collinear (or coincident) model points leave the rotation about their line free.
    const Eigen::JacobiSVD<Eigen::Matrix3Xd> shape(da);
    if (shape.singularValues()(1) < 1e-6 * std::max(1.0, shape.singularValues()(0))) {
        fit.why_invalid = "markers are collinear";
        return fit;
    }
    const Eigen::Matrix3d cov = db * da.transpose();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;  // no reflections
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    fit.pose.linear() = R;
    fit.pose.translation() = cb - R * ca;
    double sq = 0, sum_w = 0;
    for (size_t i = 0; i < n; ++i) {
        const double wi = w(static_cast<Eigen::Index>(i));
        sq += wi * (fit.pose * model[i] - measured[i]).squaredNorm();
        sum_w += wi;
    }
    fit.rms_mm = std::sqrt(sq / sum_w);
    fit.valid = true;
    return fit;
}

}  // namespace nirtrack::geometry
