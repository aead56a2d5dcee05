// The registered error: how far the tracker's published positions, in the
// robot's base frame through the calibration in force, are from where the
// robot says each marker is -- its reported pose, the calibrated fixture
// offset and the fixture's marker layout -- with no fit on the evaluation
// data. What a robot controller that uses our positions meets. No DDS, no
// files (docs/evaluation.md).
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "nirtrack/eval/metrics.h"

namespace nirtrack::eval {

struct PoseSample {
    int64_t t_ns = 0;
    Eigen::Isometry3d base_T_fixture = Eigen::Isometry3d::Identity();
};
using PoseTrajectory = std::vector<PoseSample>;  // sorted by t_ns

// The pose at t: translation linear and rotation slerped between the samples
// on either side. None before the first or after the last sample, or where
// those two are more than max_gap_ns apart (a dropout is not bridged).
std::optional<Eigen::Isometry3d> pose_at(const PoseTrajectory& robot, int64_t t_ns,
                                         int64_t max_gap_ns = 50'000'000);

// Statistics of error vectors e_i = measured - reference, mm.
struct VectorErrorStats {
    size_t n = 0;
    Eigen::Vector3d bias = Eigen::Vector3d::Zero();    // mean vector
    Eigen::Vector3d spread = Eigen::Vector3d::Zero();  // per-axis standard deviation about the bias
    double spread_mm = 0.0;  // sqrt(mean |e - bias|^2): the error left once the bias is removed
    double rmse = 0.0;       // sqrt(mean |e|^2)
    double p95 = 0.0;        // 95th percentile of |e|
    double max = 0.0;
    size_t gross = 0;  // |e| > gross_mm
};
VectorErrorStats vector_error_stats(const std::vector<Eigen::Vector3d>& errors, double gross_mm = 1.0);

// A marker further than this (median, mm) from every layout point is on none of them.
constexpr double kMaxMedianToLayoutMm = 5.0;

// Which layout point each measured marker is. Per (marker, point) pair the
// median distance between the marker's positions and the point where the
// robot puts it; the assignment with the smallest sum of medians (every
// permutation up to 8 points, greedy beyond). A marker whose median is above
// max_median_mm is on none of them (a glint, a marker on something else).
struct LayoutMatch {
    std::map<uint32_t, size_t> point_of_id;
    std::map<uint32_t, double> median_mm;  // of each matched marker to its point
    std::vector<uint32_t> unmatched;
};
LayoutMatch match_layout(const std::map<uint32_t, Trajectory>& markers, const PoseTrajectory& robot,
                         const std::vector<Eigen::Vector3d>& layout_mm,
                         double max_median_mm = kMaxMedianToLayoutMm);

struct RegisteredSample {
    int64_t t_ns = 0;
    Eigen::Vector3d measured = Eigen::Vector3d::Zero();   // base frame
    Eigen::Vector3d reference = Eigen::Vector3d::Zero();  // where the robot puts it, base frame
    Eigen::Vector3d error = Eigen::Vector3d::Zero();      // measured - reference, in the components' frame
};
struct RegisteredErrors {
    VectorErrorStats stats;  // components in the frame components_R_base rotates the base frame into
    std::vector<RegisteredSample> samples;  // every evaluated sample
};

// The error of `measured` (base frame) against base_T_fixture(t) * point_in_fixture, the robot's
// pose interpolated at each sample's own time. Samples where the robot has no pose are left out.
RegisteredErrors registered_errors(const Trajectory& measured, const PoseTrajectory& robot,
                                   const Eigen::Vector3d& point_in_fixture,
                                   const Eigen::Matrix3d& components_R_base = Eigen::Matrix3d::Identity(),
                                   double gross_mm = 1.0, int64_t max_gap_ns = 50'000'000);

// The average of the markers `ids` in the samples where all of them have a position (the same
// t_ns): the tool, as the paper averages its markers.
Trajectory average_where_all(const std::map<uint32_t, Trajectory>& markers, const std::vector<uint32_t>& ids);

// The registered error of a run: each marker matched to its layout point (by the ids given, or by
// match_layout on the samples at their own time), each evaluated at its own time and at arrival,
// and the tool: the average of the matched markers where all were measured, against the average
// of their layout points.
struct RegisteredRow {
    std::string system;            // "NIR-3D tool" or "marker <id>"
    std::optional<uint32_t> id;    // a marker's
    std::vector<size_t> points;    // its layout point(s)
    double median_mm = 0.0;        // a marker's median distance to its point (the match)
    RegisteredErrors at_exposure;  // the robot's pose at each sample's own time
    RegisteredErrors at_arrival;   // ... at the time the sample reached the recorder
};
struct RegisteredReport {
    std::vector<RegisteredRow> rows;  // the tool first (when two or more markers matched), then the markers
    std::vector<uint32_t> unmatched;  // measured ids on no layout point
};
RegisteredReport registered_report(const std::map<uint32_t, TimedTrajectory>& markers,
                                   const PoseTrajectory& robot, const std::vector<Eigen::Vector3d>& layout_mm,
                                   const std::map<uint32_t, size_t>& ids_given,
                                   const Eigen::Matrix3d& components_R_base = Eigen::Matrix3d::Identity(),
                                   double gross_mm = 1.0, double max_median_mm = kMaxMedianToLayoutMm);

}  // namespace nirtrack::eval
