#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <chrono>

#include "tests/bench/icp/peers.h"

namespace hair::bench {

PeerRun PclPointToPlane(const PointCloud& source, const PointCloud& target, const Eigen::Matrix4d& init, double max_distance_m, int iterations) {
  auto to_pcl = [](const PointCloud& c) {
    auto out = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    out->resize(c.size());
    for (size_t i = 0; i < c.size(); ++i) {
      (*out)[i].getVector3fMap() = c.points[i];
      (*out)[i].getNormalVector3fMap() = c.normals[i];
    }
    return out;
  };
  auto src = to_pcl(source), tgt = to_pcl(target);
  PeerRun run;
  const auto start = std::chrono::steady_clock::now();
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal, double> icp;
  icp.setInputSource(src);
  icp.setInputTarget(tgt);
  if (max_distance_m > 0) icp.setMaxCorrespondenceDistance(max_distance_m);
  if (iterations > 0) icp.setMaximumIterations(iterations);
  pcl::PointCloud<pcl::PointNormal> aligned;
  icp.align(aligned, init);
  run.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.target_from_source = icp.getFinalTransformation();
  run.note = icp.hasConverged() ? "converged" : "not converged";
  return run;
}

}  // namespace hair::bench
