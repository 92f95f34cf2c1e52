// The ICP benchmark's peers, each behind plain data so that PCL and Open3D headers stay apart.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/core/point_cloud.h"

namespace hair::bench {

struct PeerRun {
  Eigen::Matrix4d target_from_source = Eigen::Matrix4d::Identity();
  double time_s = 0;
  int iterations = -1;                                                      // -1 where the library does not say
  Eigen::Matrix4d coarse_target_from_source = Eigen::Matrix4d::Identity();  // global peers: before ICP
  double coarse_time_s = 0;                                                 // global peers: up to the coarse pose
  std::string note;
};

// pcl::IterativeClosestPointWithNormals<PointNormal, PointNormal> (point-to-plane). `max_distance_m`
// <= 0 leaves PCL's default correspondence distance; `iterations` <= 0 leaves its default count.
PeerRun PclPointToPlane(const PointCloud& source, const PointCloud& target, const Eigen::Matrix4d& init, double max_distance_m, int iterations);

// open3d::pipelines::registration::RegistrationICP with TransformationEstimationPointToPlane.
// Returns a run with note "Open3D not built" where the package was missing at configure time.
PeerRun Open3dPointToPlane(const PointCloud& source, const PointCloud& target, const Eigen::Matrix4d& init, double max_distance_m, int iterations);

// Open3D's global registration followed by its ICP: VoxelDownSample(voxel_m), normals and
// ComputeFPFHFeature (radii 2 and 5 voxels), RegistrationRANSACBasedOnFeatureMatching (mutual
// filter, edge-length 0.9 and distance checks, inliers within 1.5 voxels, 100000 iterations,
// confidence 0.999), then RegistrationICP point-to-plane within icp_distance_m (50 iterations)
// on the clouds as given (with their normals). Seeded with open3d::utility::random::Seed.
PeerRun Open3dRansacThenIcp(const PointCloud& source, const PointCloud& target, double voxel_m, double icp_distance_m, int seed);

}  // namespace hair::bench
