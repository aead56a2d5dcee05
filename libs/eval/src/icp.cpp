// ICP with PCL, in its own translation unit (PCL headers stay here).
// GCC 12 reports -Warray-bounds inside Eigen's SSE code as PCL instantiates it.
#pragma GCC diagnostic ignored "-Warray-bounds"
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include "nirtrack/eval/metrics.h"

namespace nirtrack::eval {

Result<Eigen::Isometry3d> icp_refine(const std::vector<Eigen::Vector3d>& source,
                                     const std::vector<Eigen::Vector3d>& target,
                                     const Eigen::Isometry3d& initial, const AlignOptions& o,
                                     double* fitness_mm, bool* converged) {
    if (source.size() < 3 || target.size() < 3)
        return Result<Eigen::Isometry3d>::error("ICP needs at least 3 points each");
    // Centre everything on the target's centroid: PCL works in float.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : target) c += p;
    c /= static_cast<double>(target.size());
    pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>),
        dst(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : source) {
        const Eigen::Vector3d q = initial * p - c;
        src->push_back(
            pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
    }
    for (const auto& p : target) {
        const Eigen::Vector3d q = p - c;
        dst->push_back(
            pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())));
    }
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(src);
    icp.setInputTarget(dst);
    icp.setMaxCorrespondenceDistance(o.icp_max_distance_mm);
    icp.setMaximumIterations(o.icp_iterations);
    icp.setTransformationEpsilon(1e-12);
    icp.setEuclideanFitnessEpsilon(1e-10);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    icp.align(aligned);
    if (converged) *converged = icp.hasConverged();
    if (fitness_mm)
        *fitness_mm = std::sqrt(icp.getFitnessScore(o.icp_max_distance_mm * o.icp_max_distance_mm));
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.matrix() = icp.getFinalTransformation().cast<double>();
    // target frame: p_ref = c + delta * (initial * p - c)
    Eigen::Isometry3d to_c = Eigen::Isometry3d::Identity(), from_c = Eigen::Isometry3d::Identity();
    to_c.translation() = -c;
    from_c.translation() = c;
    return from_c * delta * to_c * initial;
}

}  // namespace nirtrack::eval
