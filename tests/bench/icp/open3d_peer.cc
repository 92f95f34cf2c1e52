#include <chrono>

#include "tests/bench/icp/peers.h"

#ifdef HAIR_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#endif

namespace hair::bench {

PeerRun Open3dPointToPlane(const PointCloud& source, const PointCloud& target, const Eigen::Matrix4d& init, double max_distance_m, int iterations) {
  PeerRun run;
#ifdef HAIR_HAVE_OPEN3D
  namespace reg = open3d::pipelines::registration;
  auto to_o3d = [](const PointCloud& c) {
    open3d::geometry::PointCloud out;
    out.points_.reserve(c.size());
    out.normals_.reserve(c.size());
    for (size_t i = 0; i < c.size(); ++i) {
      out.points_.push_back(c.points[i].cast<double>());
      out.normals_.push_back(c.normals[i].cast<double>());
    }
    return out;
  };
  const auto src = to_o3d(source), tgt = to_o3d(target);
  const auto start = std::chrono::steady_clock::now();
  const reg::RegistrationResult r = reg::RegistrationICP(src, tgt, max_distance_m, init, reg::TransformationEstimationPointToPlane(),
                                                         reg::ICPConvergenceCriteria(1e-6, 1e-6, iterations));
  run.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.target_from_source = r.transformation_;
  run.note = "fitness " + std::to_string(r.fitness_);
#else
  (void)source, (void)target, (void)init, (void)max_distance_m, (void)iterations;
  run.note = "Open3D not built";
#endif
  return run;
}

}  // namespace hair::bench
