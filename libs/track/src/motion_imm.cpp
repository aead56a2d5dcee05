#include "nirtrack/track/motion_imm.h"

#include <algorithm>
#include <cmath>

namespace nirtrack::track {

ImmEstimate Imm1D::update(int64_t stamp_ns, double z_mm, double sigma_mm) {
    const double R = sigma_mm * sigma_mm;
    const double dt = static_cast<double>(stamp_ns - stamp_ns_) * 1e-9;
    if (stamp_ns_ == 0 || dt <= 0 || dt > params_.max_gap_s) {
        for (int j = 0; j < 2; ++j) {
            x_[j] = Eigen::Vector2d(z_mm, 0);
            P_[j] = Eigen::Vector2d(R, std::pow(params_.initial_velocity_sigma_mm_s, 2)).asDiagonal();
            mu_[j] = 0.5;
        }
        stamp_ns_ = stamp_ns;
        return combined();
    }
    stamp_ns_ = stamp_ns;
    // Mixing: each model starts from the mixture of both, weighted by the
    // probability that the system was in model i and is now in model j.
    const double p = std::clamp(params_.switch_per_frame, 0.0, 0.5);
    const double pi[2][2] = {{1 - p, p}, {p, 1 - p}};
    Eigen::Vector2d x0[2];
    Eigen::Matrix2d P0[2];
    double c[2];
    for (int j = 0; j < 2; ++j) {
        c[j] = pi[0][j] * mu_[0] + pi[1][j] * mu_[1];
        x0[j].setZero();
        for (int i = 0; i < 2; ++i) x0[j] += (pi[i][j] * mu_[i] / c[j]) * x_[i];
        P0[j].setZero();
        for (int i = 0; i < 2; ++i) {
            const Eigen::Vector2d d = x_[i] - x0[j];
            P0[j] += (pi[i][j] * mu_[i] / c[j]) * (P_[i] + d * d.transpose());
        }
    }
    // Each model: constant-velocity predict, position update, likelihood.
    Eigen::Matrix2d F;
    F << 1, dt, 0, 1;
    double likelihood[2];
    for (int j = 0; j < 2; ++j) {
        const double a = j == 0 ? params_.low_accel_mm_s2 : params_.high_accel_mm_s2;
        Eigen::Matrix2d Q;
        Q << dt * dt * dt * dt / 4, dt * dt * dt / 2, dt * dt * dt / 2, dt * dt;
        Q *= a * a;
        Eigen::Vector2d x = F * x0[j];
        Eigen::Matrix2d P = F * P0[j] * F.transpose() + Q;
        const double S = P(0, 0) + R;
        const double y = z_mm - x(0);
        const Eigen::Vector2d K = P.col(0) / S;
        x += K * y;
        P -= K * P.row(0);
        x_[j] = x;
        P_[j] = 0.5 * (P + P.transpose());
        likelihood[j] = std::exp(-0.5 * y * y / S) / std::sqrt(2 * M_PI * S);
    }
    const double total = c[0] * likelihood[0] + c[1] * likelihood[1];
    if (total > 0 && std::isfinite(total)) {
        for (int j = 0; j < 2; ++j) mu_[j] = c[j] * likelihood[j] / total;
    } else {  // both models far off (a jump): trust the manoeuvre model
        mu_[0] = 0.0;
        mu_[1] = 1.0;
    }
    mu_[0] = std::clamp(mu_[0], 1e-6, 1 - 1e-6);
    mu_[1] = 1 - mu_[0];
    return combined();
}

ImmEstimate Imm1D::combined() const {
    Eigen::Vector2d x = mu_[0] * x_[0] + mu_[1] * x_[1];
    Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
    for (int j = 0; j < 2; ++j) {
        const Eigen::Vector2d d = x_[j] - x;
        P += mu_[j] * (P_[j] + d * d.transpose());
    }
    return {x(0), x(1), std::sqrt(std::max(0.0, P(0, 0)))};
}

}  // namespace nirtrack::track
