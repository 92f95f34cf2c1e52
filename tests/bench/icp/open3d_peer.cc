#include <chrono>

#include "tests/bench/icp/peers.h"

#ifdef HAIR_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Random.h>
#endif

namespace hair::bench {
#ifdef HAIR_HAVE_OPEN3D
namespace {

open3d::geometry::PointCloud ToOpen3d(const PointCloud& c) {
  open3d::geometry::PointCloud out;
  out.points_.reserve(c.size());
  for (size_t i = 0; i < c.size(); ++i) out.points_.push_back(c.points[i].cast<double>());
  if (c.normals.size() == c.size())
    for (const auto& n : c.normals) out.normals_.push_back(n.cast<double>());
  return out;
}

}  // namespace
#endif

PeerRun Open3dRansacThenIcp(const PointCloud& source, const PointCloud& target, double voxel_m, double icp_distance_m, int seed) {
  PeerRun run;
#ifdef HAIR_HAVE_OPEN3D
  namespace reg = open3d::pipelines::registration;
  using open3d::geometry::KDTreeSearchParamHybrid;
  const auto src = ToOpen3d(source), tgt = ToOpen3d(target);
  open3d::utility::random::Seed(seed);
  const auto start = std::chrono::steady_clock::now();
  // Open3D's global registration recipe: voxel centroids, normals within 2 voxels, FPFH within 5,
  // RANSAC on feature matches with edge-length and distance checks, inliers within 1.5 voxels.
  auto describe = [&](const open3d::geometry::PointCloud& c) {
    auto down = c.VoxelDownSample(voxel_m);
    down->EstimateNormals(KDTreeSearchParamHybrid(2 * voxel_m, 30));
    down->OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
    auto f = reg::ComputeFPFHFeature(*down, KDTreeSearchParamHybrid(5 * voxel_m, 100));
    return std::make_pair(down, f);
  };
  const auto [sd, sf] = describe(src);
  const auto [td, tf] = describe(tgt);
  const double d = 1.5 * voxel_m;
  const reg::CorrespondenceCheckerBasedOnEdgeLength edge(0.9);
  const reg::CorrespondenceCheckerBasedOnDistance dist(d);
  const reg::RegistrationResult coarse = reg::RegistrationRANSACBasedOnFeatureMatching(
      *sd, *td, *sf, *tf, true, d, reg::TransformationEstimationPointToPoint(false), 3, {edge, dist}, reg::RANSACConvergenceCriteria(100000, 0.999));
  const auto mid = std::chrono::steady_clock::now();
  const reg::RegistrationResult r = reg::RegistrationICP(src, tgt, icp_distance_m, coarse.transformation_,
                                                         reg::TransformationEstimationPointToPlane(), reg::ICPConvergenceCriteria(1e-6, 1e-6, 50));
  const auto end = std::chrono::steady_clock::now();
  run.time_s = std::chrono::duration<double>(end - start).count();
  run.target_from_source = r.transformation_;
  run.coarse_target_from_source = coarse.transformation_;
  run.coarse_time_s = std::chrono::duration<double>(mid - start).count();
  run.note = std::to_string(sd->points_.size()) + " -> " + std::to_string(td->points_.size()) + " points, RANSAC fitness " +
             std::to_string(coarse.fitness_) + ", ICP fitness " + std::to_string(r.fitness_);
#else
  (void)source, (void)target, (void)voxel_m, (void)icp_distance_m, (void)seed;
  run.note = "Open3D not built";
#endif
  return run;
}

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
