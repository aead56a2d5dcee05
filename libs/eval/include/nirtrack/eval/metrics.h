// The seed paper's accuracy protocol (section II.F, Tables I-II) on plain
// trajectories: align a measured trajectory to the robot's path (a rough
// alignment from time correspondences, then ICP), then the RMSE to the
// reference point closest in time (which exposes lag), its X/Y/Z components in
// the measuring camera's frame, the error to the closest point in space, and
// the 95 % one-sided confidence bound. No DDS, no files (docs/evaluation.md).
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/common/result.h"

namespace nirtrack::eval {

struct Sample {
    int64_t t_ns = 0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
};
using Trajectory = std::vector<Sample>;  // sorted by t_ns

// One measured trajectory twice: stamped when the sample reached the recorder
// (what a robot would act on: exposes lag, as the paper measured) and at its
// own time: the exposure stamp (what the tracker says it measured), or the
// time the tracker predicted it to (MarkerArray.predicted_stamp_ns).
struct TimedTrajectory {
    Trajectory arrival;
    Trajectory exposure;
};

// Statistics of a set of errors e_i >= 0 (norms, or absolute components).
struct ErrorStats {
    size_t n = 0;
    double rmse = 0.0;  // sqrt(mean(e^2))
    double mean = 0.0;
    double std = 0.0;  // sample standard deviation
    double ci95 =
        0.0;  // one-sided 95 % upper confidence bound of the mean: mean + t(0.95, n-1) std / sqrt(n)
    double max = 0.0;
};
ErrorStats error_stats(const std::vector<double>& errors);

// The q-th quantile (0..1) of v, nearest rank; NaN when v is empty.
double percentile(std::vector<double> v, double q);

// Student's t quantile t(0.95, dof), one-sided (1.645 for large dof).
double student_t95(size_t dof);

// The reference sample closest in time to t (the paper compares with the
// nearest robot sample, no interpolation). `reference` sorted, not empty.
const Sample& closest_in_time(const Trajectory& reference, int64_t t_ns);

// The closest point to `p` on the polyline through the reference samples.
Eigen::Vector3d closest_on_path(const Trajectory& reference, const Eigen::Vector3d& p);

struct AlignOptions {
    bool icp = true;
    double icp_max_distance_mm = 5.0;  // ICP correspondences farther than this are ignored
    int icp_iterations = 100;
    double static_spread_mm = 1.0;  // a trajectory spanning less is aligned by translation only
    // A trajectory this close to a line (second to first principal extent) is aligned by a
    // translation across the line only: rotation about the line is not observable, and along
    // it an offset cannot be told from a lag (kept, so lag is still measured).
    double collinear_ratio = 0.1;
    // The measured trajectory is already in the reference's frame (up to calibration errors):
    // a path along a line is then aligned by translation; otherwise (another camera's frame)
    // by Umeyama without ICP, which cannot slide it along the line.
    bool same_frame = true;
    // On a path along a line, keep the along-line offset (it is where lag shows). Off for a
    // single marker, whose offset from the robot's reference point along the line is unknown.
    bool keep_along_line = true;
};

struct Alignment {
    Eigen::Isometry3d reference_T_measured = Eigen::Isometry3d::Identity();
    double rough_rms_mm = 0.0;  // after the rough alignment (time correspondences, Umeyama)
    double icp_rms_mm = 0.0;    // ICP's fitness (closest points) after refinement
    bool icp_converged = false;
    bool translation_only = false;
    std::string method;  // "umeyama+icp", "umeyama", "translation"
};

// Aligns `measured` to `reference`: Umeyama on the pairs (measured sample,
// reference sample closest in time), then point-to-point ICP (PCL) of the
// measured points onto the reference path. Errors: too few samples, no overlap in time.
Result<Alignment> align_to_reference(const Trajectory& measured, const Trajectory& reference,
                                     const AlignOptions& options = {});

// ICP alone (PCL), from `initial`: the refinement step, exposed for tests.
Result<Eigen::Isometry3d> icp_refine(const std::vector<Eigen::Vector3d>& source,
                                     const std::vector<Eigen::Vector3d>& target,
                                     const Eigen::Isometry3d& initial, const AlignOptions& options,
                                     double* fitness_mm, bool* converged);

// The white noise of a reference trajectory, mm (the norm: the root of the
// sum of the three axes' variances), from its own samples: second
// differences (p[k+1] - 2 p[k] + p[k-1] for evenly spaced samples, the
// spacing-weighted form otherwise) have 6 times the variance of white noise
// and almost none of a smooth motion's; per axis 1.4826 MAD / sqrt(6), so that
// corners do not count. Noise correlated over several samples is not seen:
// a lower bound. 0 with fewer than 10 usable triples.
double reference_noise_mm(const Trajectory& reference);

// What the reference itself adds to the error to its sample closest in
// time: what a measurement without any error would score under the protocol.
struct ReferenceFloor {
    double noise_mm = 0.0;     // reference_noise_mm
    double sampling_mm = 0.0;  // RMS of |v (t_closest - t)|: the path moves between t and its closest sample
    double floor_mm = 0.0;     // sqrt(noise^2 + sampling^2)
};

struct TrajectoryErrors {
    size_t samples = 0;
    ReferenceFloor floor;  // the sampling term for these samples' times, the noise of the whole reference
    ErrorStats norm;       // |p - r(t)|, r the reference closest in time
    ErrorStats x, y, z;    // components of that error in the measured trajectory's frame
    ErrorStats spatial;    // distance to the closest point of the reference path
    Alignment alignment;
};

// Aligns, then computes every error of the paper. Samples outside the
// reference's time span (by more than max_gap_ns) are left out. The X/Y/Z
// components are given in the frame `components_R_measured` rotates the
// measured frame into (identity: the measured trajectory's own frame).
Result<TrajectoryErrors> evaluate(const Trajectory& measured, const Trajectory& reference,
                                  const AlignOptions& options = {}, int64_t max_gap_ns = 50'000'000,
                                  const Eigen::Matrix3d& components_R_measured = Eigen::Matrix3d::Identity());

}  // namespace nirtrack::eval
