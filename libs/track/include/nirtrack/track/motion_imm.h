// A one-dimensional interacting-multiple-model (IMM) filter of a position
// measured every frame: two constant-velocity Kalman filters, one with a low
// acceleration noise (smooth motion: static, slow constant speed) and one
// with a high one (turns, cardiac motion), mixed by their likelihoods with a
// Markov switch between them (Blom & Bar-Shalom 1988). A single
// constant-velocity filter must choose: its process noise is either high,
// and the measurement noise passes through, or low, and it overshoots every
// turn. The IMM smooths where the motion is smooth and follows where it is
// not, within a frame or two.
//
// Used by the tracker for the z that a tool's pose gives each of its markers
// (docs/tracking.md, "Smoothing the pose z").
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace nirtrack::track {

struct ImmParams {
    double low_accel_mm_s2 = 2.0;     // smooth model: white-acceleration noise (sigma)
    double high_accel_mm_s2 = 100.0;  // manoeuvre model
    double switch_per_frame = 0.01;   // Markov probability of switching model per update
    double initial_velocity_sigma_mm_s = 50.0;
    double max_gap_s = 0.5;  // a longer gap (or a stamp going back) restarts the filter
};

struct ImmEstimate {
    double position_mm = 0;
    double velocity_mm_s = 0;
    double sigma_mm = 0;  // of the position
};

class Imm1D {
public:
    explicit Imm1D(ImmParams params = {}) : params_(params) {}

    // A measurement z (sigma > 0) at stamp; returns the posterior at that stamp.
    ImmEstimate update(int64_t stamp_ns, double z_mm, double sigma_mm);

private:
    ImmEstimate combined() const;

    ImmParams params_;
    int64_t stamp_ns_ = 0;
    Eigen::Vector2d x_[2];
    Eigen::Matrix2d P_[2];
    double mu_[2] = {0.5, 0.5};
};

}  // namespace nirtrack::track
