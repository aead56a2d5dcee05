#include "nirtrack/track/fusion3d.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace nirtrack::track {

void MarkerFilter3D::predict(Vec6& x, Mat6& P, double dt) const {
    if (dt <= 0) return;
    Mat6 F = Mat6::Identity();
    Mat6 Q = Mat6::Zero();
    for (int a = 0; a < 3; ++a) {
        const double accel =
            a == 2 && params_.accel_z_mm_s2 > 0 ? params_.accel_z_mm_s2 : params_.accel_mm_s2;
        const double q = accel * accel;
        F(a, a + 3) = dt;
        Q(a, a) = q * dt * dt * dt / 3;
        Q(a, a + 3) = Q(a + 3, a) = q * dt * dt / 2;
        Q(a + 3, a + 3) = q * dt;
    }
    x = F * x;
    P = F * P * F.transpose() + Q;
}

void MarkerFilter3D::update_uv(Vec6& x, Mat6& P, const Entry& e, bool hold_z) const {
    const double px = x(0), py = x(1), pz = x(2);
    if (pz < 1.0) return;  // behind or at the camera: the projection is meaningless
    const double iz = 1.0 / pz;
    const Eigen::Vector2d h(params_.fx * px * iz + params_.cx, params_.fy * py * iz + params_.cy);
    Eigen::Matrix<double, 2, 6> H = Eigen::Matrix<double, 2, 6>::Zero();
    H(0, 0) = params_.fx * iz;
    H(0, 2) = -params_.fx * px * iz * iz;
    H(1, 1) = params_.fy * iz;
    H(1, 2) = -params_.fy * py * iz * iz;
    if (hold_z)
        H(0, 2) = H(1, 2) =
            0;  // z is not estimated from the image (with P's z terms decoupled: K's z rows are 0)
    const Eigen::Matrix2d S = H * P * H.transpose() + e.uv_cov;
    const Eigen::Matrix<double, 6, 2> K = P * H.transpose() * S.inverse();
    x += K * (e.uv - h);
    const Mat6 I_KH = Mat6::Identity() - K * H;
    P = I_KH * P * I_KH.transpose() + K * e.uv_cov * K.transpose();  // Joseph form: stays symmetric positive
}

void MarkerFilter3D::update_z(Vec6& x, Mat6& P, double z, double var) {
    const double s = P(2, 2) + var;
    const Vec6 K = P.col(2) / s;
    x += K * (z - x(2));
    P -= K * P.row(2);
    P = 0.5 * (P + P.transpose());
}

void MarkerFilter3D::add_frame(int64_t stamp_ns, const std::optional<Eigen::Vector2d>& uv,
                               const Eigen::Matrix2d& uv_cov) {
    Entry e;
    e.stamp_ns = stamp_ns;
    e.frame = true;
    if (uv) {
        e.has_uv = true;
        e.uv = *uv;
        e.uv_cov = uv_cov;
    }
    if (!history_.empty() && stamp_ns <= history_.back().stamp_ns) return;  // out of order: ignored
    history_.push_back(e);
    if (initialised_ && history_.size() >= 2) refilter(history_.size() - 1);
    trim();
}

std::optional<Eigen::Vector2d> MarkerFilter3D::uv_at(int64_t stamp_ns) const {
    const Entry* before = nullptr;
    const Entry* after = nullptr;
    for (const Entry& e : history_) {
        if (!e.has_uv || e.uv_from_tool) continue;  // only where it was seen
        if (e.stamp_ns <= stamp_ns) before = &e;
        if (e.stamp_ns >= stamp_ns) {
            after = &e;
            break;
        }
    }
    const auto secs = [](int64_t ns) { return std::abs(static_cast<double>(ns)) * 1e-9; };
    if (before && after) {
        if (before == after) return before->uv;
        const double span = static_cast<double>(after->stamp_ns - before->stamp_ns);
        if (span * 1e-9 <= params_.uv_interpolate_gap_s) {
            const double a = static_cast<double>(stamp_ns - before->stamp_ns) / span;
            return (1 - a) * before->uv + a * after->uv;
        }
    }
    const Entry* nearest = nullptr;
    for (const Entry* e : {before, after}) {
        if (e && secs(e->stamp_ns - stamp_ns) <= params_.uv_match_s &&
            (!nearest || secs(e->stamp_ns - stamp_ns) < secs(nearest->stamp_ns - stamp_ns))) {
            nearest = e;
        }
    }
    if (nearest) return nearest->uv;
    return std::nullopt;
}

bool MarkerFilter3D::add_depth(int64_t stamp_ns, double z_mm, double sigma_mm) {
    if (history_.empty() || stamp_ns < history_.front().stamp_ns || !(z_mm > 0) || !std::isfinite(z_mm) ||
        !(sigma_mm > 0)) {
        return false;
    }
    last_outlier_ = last_cover_ = false;
    const std::optional<Eigen::Vector2d> uv = uv_at(stamp_ns);
    if (!uv) return false;
    auto it = std::find_if(history_.begin(), history_.end(),
                           [&](const Entry& e) { return e.stamp_ns >= stamp_ns; });
    size_t idx = static_cast<size_t>(it - history_.begin());
    bool restart = false;
    // Gate against the filter's own prediction at that time.
    if (initialised_ && idx > 0 && history_[idx - 1].posterior_valid) {
        Vec6 x = history_[idx - 1].x;
        Mat6 P = history_[idx - 1].P;
        predict(x, P, static_cast<double>(stamp_ns - history_[idx - 1].stamp_ns) * 1e-9);
        const double innovation = std::abs(z_mm - x(2));
        // Seen hidden or partly hidden a moment ago, and this depth is in front of it: the cover's.
        const int64_t cover_from = stamp_ns - static_cast<int64_t>(params_.depth_cover_s * 1e9);
        if (params_.depth_cover_s > 0 && z_mm < x(2) - params_.depth_gate_min_mm &&
            std::any_of(history_.begin(), history_.end(), [&](const Entry& e) {
                return e.frame && (!e.has_uv || e.uv_from_tool) && e.stamp_ns >= cover_from &&
                       e.stamp_ns <= stamp_ns;
            })) {
            last_outlier_ = last_cover_ = true;
            return false;
        }
        const double gate = std::max(params_.depth_gate_min_mm,
                                     params_.depth_gate_sigma * std::sqrt(P(2, 2) + sigma_mm * sigma_mm));
        // A tool's marker whose z its tool gave after this depth's exposure needs more outliers in
        // a row: the tool's pose, anchored to the depth over many frames, rides out a depth frame or
        // two that are off, and a restart sets the two against each other (below).
        if (innovation > gate) {
            const bool tool_z_after =
                std::any_of(it, history_.end(), [](const Entry& later) { return later.has_tool_z; });
            if (++outlier_streak_ <
                (tool_z_after ? params_.depth_outlier_reset_tool : params_.depth_outlier_reset)) {
                last_outlier_ = true;
                return false;
            }
            restart = true;
        }
    }
    outlier_streak_ = 0;
    // Put the depth measurement in at its own time.
    if (it == history_.end() || it->stamp_ns != stamp_ns) {
        Entry e;
        e.stamp_ns = stamp_ns;
        it = history_.insert(it, e);
    }
    it->has_z = true;
    it->z_mm = z_mm;
    it->z_var = sigma_mm * sigma_mm;
    depth_stamp_ns_ = std::max(depth_stamp_ns_, stamp_ns);

    const bool before_start = restart || !initialised_ || idx == 0 || !history_[idx - 1].posterior_valid;
    if (before_start) {
        // (Re)initialise here from the ray through the marker and the depth.
        Entry& e = history_[idx];
        const double xn = (uv->x() - params_.cx) / params_.fx, yn = (uv->y() - params_.cy) / params_.fy;
        e.x.setZero();
        e.x.head<3>() = Eigen::Vector3d(xn * z_mm, yn * z_mm, z_mm);
        e.P.setZero();
        const double lateral_x = z_mm / params_.fx, lateral_y = z_mm / params_.fy;
        e.P(0, 0) = lateral_x * lateral_x * 0.25 + xn * xn * e.z_var;
        e.P(1, 1) = lateral_y * lateral_y * 0.25 + yn * yn * e.z_var;
        e.P(2, 2) = e.z_var;
        e.P(0, 2) = e.P(2, 0) = xn * e.z_var;
        e.P(1, 2) = e.P(2, 1) = yn * e.z_var;
        const double sv = params_.initial_velocity_sigma_mm_s;
        for (int a = 3; a < 6; ++a) e.P(a, a) = sv * sv;
        e.posterior_valid = true;
        for (size_t k = 0; k < idx; ++k) history_[k].posterior_valid = false;
        if (restart) {
            // The depth wins: a tool's z and position after it were gated against the state now
            // declared wrong, and its next ones still carry the tool's old anchor. Put in against
            // the new state a few ms after the depth, they would turn the disagreement into a z
            // velocity of hundreds of mm/s and carry z off its ray; they are left out until one
            // agrees with the depth within fusion.depth_gate_min_mm (the anchor has followed).
            for (size_t k = idx + 1; k < history_.size(); ++k) {
                Entry& later = history_[k];
                later.has_tool_z = false;
                if (later.uv_from_tool) later.has_uv = later.uv_from_tool = false;
            }
            tool_suspended_ = true;
        }
        initialised_ = true;
        refilter(idx + 1);
    } else {
        refilter(idx);
    }
    return true;
}

bool MarkerFilter3D::add_tool_z(int64_t stamp_ns, double z_mm, double sigma_mm) {
    return add_from_tool(stamp_ns, nullptr, nullptr, z_mm, sigma_mm);
}

bool MarkerFilter3D::add_tool_position(int64_t stamp_ns, const Eigen::Vector2d& uv,
                                       const Eigen::Matrix2d& uv_cov, double z_mm, double sigma_mm) {
    if (!uv.allFinite() || !uv_cov.allFinite()) return false;
    return add_from_tool(stamp_ns, &uv, &uv_cov, z_mm, sigma_mm);
}

bool MarkerFilter3D::add_from_tool(int64_t stamp_ns, const Eigen::Vector2d* uv, const Eigen::Matrix2d* uv_cov,
                                   double z_mm, double sigma_mm) {
    if (!initialised_ || !(z_mm > 0) || !std::isfinite(z_mm) || !(sigma_mm > 0)) return false;
    auto it = std::find_if(history_.begin(), history_.end(),
                           [&](const Entry& e) { return e.stamp_ns == stamp_ns; });
    if (it == history_.end() || !it->posterior_valid || (uv && it->has_uv)) return false;
    const double innovation = std::abs(z_mm - it->x(2));
    const double gate =
        tool_suspended_ ? params_.depth_gate_min_mm
                        : std::max(params_.depth_gate_min_mm,
                                   params_.depth_gate_sigma * std::sqrt(it->P(2, 2) + sigma_mm * sigma_mm));
    if (innovation > gate) return false;
    tool_suspended_ = false;
    if (uv) {
        it->has_uv = true;
        it->uv_from_tool = true;
        it->uv = *uv;
        it->uv_cov = *uv_cov;
    }
    it->has_tool_z = true;
    it->tool_z_mm = z_mm;
    it->tool_z_var = sigma_mm * sigma_mm;
    refilter(static_cast<size_t>(it - history_.begin()));
    return true;
}

void MarkerFilter3D::refilter(size_t from) {
    for (size_t i = std::max<size_t>(from, 1); i < history_.size(); ++i) {
        const Entry& prev = history_[i - 1];
        if (!prev.posterior_valid) continue;
        Entry& e = history_[i];
        Vec6 x = prev.x;
        Mat6 P = prev.P;
        const double dt = static_cast<double>(e.stamp_ns - prev.stamp_ns) * 1e-9;
        predict(x, P, dt);
        if (e.reset_velocity) {
            x.tail<3>().setZero();
            P.block<3, 3>(0, 3).setZero();
            P.block<3, 3>(3, 0).setZero();
            P.bottomRightCorner<3, 3>() =
                Eigen::Matrix3d::Identity() * std::pow(params_.initial_velocity_sigma_mm_s, 2);
        } else if (!e.has_uv && !e.has_z && params_.unseen_velocity_tau_s > 0) {
            x.tail<3>() *=
                std::exp(-dt / params_.unseen_velocity_tau_s);  // a hidden marker's motion fades out
        }
        // No depth for a while: hold z (the paper's hybrid) rather than let it
        // drift. Without depth, z is only weakly observable through the
        // projection, so any 2D motion the model does not explain would move
        // the marker along its ray (and the depth search with it, off the
        // marker: a run-away). So z and its velocity are decoupled from x, y:
        // the z velocity is zero, the cross-covariances are zero, and the
        // image update does not touch z; z's variance keeps growing with the
        // process noise, so the next depth measurement is gated widely.
        const bool hold_z = !e.has_z && !e.has_tool_z && depth_stamp_ns_ != 0 &&
                            static_cast<double>(e.stamp_ns - depth_stamp_ns_) * 1e-9 > params_.depth_stale_s;
        if (hold_z) {
            x(5) = 0;
            for (const int a : {2, 5}) {
                const double keep = a == 2 ? P(2, 2) : 0.0;
                P.row(a).setZero();
                P.col(a).setZero();
                P(a, a) = keep;
            }
            // With the z velocity pinned, the process noise alone would grow z's
            // variance by only q dt^3 / 3 a frame: a random walk of its own.
            P(2, 2) += params_.hold_z_diffusion_mm2_s * std::max(0.0, dt);
        }
        if (e.has_z) update_z(x, P, e.z_mm, e.z_var);
        if (e.has_uv) update_uv(x, P, e, hold_z);
        if (e.has_tool_z) update_z(x, P, e.tool_z_mm, e.tool_z_var);
        e.x = x;
        e.P = P;
        e.posterior_valid = true;
    }
}

void MarkerFilter3D::reset_velocity() {
    if (history_.empty()) return;
    history_.back().reset_velocity = true;
    if (initialised_ && history_.size() >= 2) refilter(history_.size() - 1);
}

void MarkerFilter3D::trim() {
    if (history_.empty()) return;
    const int64_t oldest = history_.back().stamp_ns - static_cast<int64_t>(params_.history_s * 1e9);
    while (history_.size() > 2 && history_.front().stamp_ns < oldest) history_.pop_front();
}

Estimate3D MarkerFilter3D::estimate() const {
    Estimate3D est;
    if (!initialised_ || history_.empty() || !history_.back().posterior_valid) return est;
    const Entry& e = history_.back();
    est.valid = true;
    est.position_mm = e.x.head<3>();
    est.velocity_mm_s = e.x.tail<3>();
    est.covariance = e.P.topLeftCorner<3, 3>();
    est.depth_stamp_ns = depth_stamp_ns_;
    return est;
}

Estimate3D MarkerFilter3D::predict_to(int64_t stamp_ns) const {
    Estimate3D est = estimate();
    if (!est.valid) return est;
    const Entry& e = history_.back();
    Vec6 x = e.x;
    Mat6 P = e.P;
    predict(x, P, static_cast<double>(stamp_ns - e.stamp_ns) * 1e-9);
    est.position_mm = x.head<3>();
    est.velocity_mm_s = x.tail<3>();
    est.covariance = P.topLeftCorner<3, 3>();
    return est;
}

}  // namespace nirtrack::track
