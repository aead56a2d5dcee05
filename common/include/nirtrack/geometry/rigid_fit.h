// The project's one rigid least-squares fit (Kabsch / Umeyama without
// scale): the rotation and translation that best map model points onto
// measured ones. Used by the tool pose (tracking), the paper's alignment
// (evaluation) and the robot registration (calibration).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace nirtrack::geometry {

struct RigidFit {
    bool valid = false;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // measured_T_model
    double rms_mm = 0;                                       // (weighted) RMS of pose * model - measured
    int points = 0;
    std::string why_invalid;
};

// Fits measured ~ pose * model over corresponding pairs. `weights` (one per
// pair, >= 0; empty: all 1) weight each pair's squared residual. Invalid,
// with the reason, for fewer than 3 pairs (or 3 with weight), mismatched
// sizes, a non-finite point or weight, or model points that are collinear
// or coincident (the rotation about their line is then free).
RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& measured,
                   const std::vector<double>& weights = {});

}  // namespace nirtrack::geometry
