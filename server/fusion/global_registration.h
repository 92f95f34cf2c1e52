// Registration of two clouds from an unknown start: both are thinned, FPFH features are matched
// and a pose is drawn by sample consensus with prerejection (PCL SampleConsensusPrerejective,
// keeping the pose with the most inliers, scoring a subset first, stopping at a confidence),
// then the point-to-plane ICP of icp.h refines it on the clouds as given.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/fusion/icp.h"

namespace hair::fusion {

struct GlobalRegistrationOptions {
  // Voxel side both clouds are thinned to for the features and the coarse pose, metres (>= 0;
  // 0 = chosen so the thinned source has about `auto_voxel_points` points).
  double voxel_m = 0;
  // Points the thinned source aims at when voxel_m is 0 (>= 100).
  int auto_voxel_points = 2500;
  // Normals of the thinned clouds from neighbours within this many voxels (> 0).
  double normal_radius_voxels = 2;
  // FPFH features from neighbours within this many voxels (> normal_radius_voxels).
  double feature_radius_voxels = 5;
  // A pose is kept when this share of the thinned source lies within inlier_voxels of the
  // thinned target under it, (0, 1].
  double min_inlier_share = 0.2;
  // Inlier distance of the coarse step, voxels (> 0).
  double inlier_voxels = 1.5;
  // Sample consensus draws at most this many 3-point samples (>= 100).
  int max_samples = 100000;
  // It stops earlier, once at least min_samples were drawn and an all-inlier sample has been drawn
  // with probability `confidence`, the best pose's inlier share taken as the inlier rate, (0, 1).
  double confidence = 0.999;
  // [1, max_samples]: a wrong pose that slides along a room's large planes can hold most points
  // within the inlier distance, so the first good-looking pose must not end the search (on the
  // split Kinect frames of the realdata test, 100 let one of 8 splits end 31 mm off; 300 none).
  int min_samples = 300;
  // Each sample point pairs with one of this many nearest targets in feature space (>= 1).
  int feature_neighbours = 3;
  // Prerejection: a sample whose edge lengths differ by more than this factor between the two
  // clouds is dropped before any pose is scored, (0, 1) (1 - largest relative difference).
  double edge_similarity = 0.9;
  // Seed of the sample draws: the same seed and clouds give the same pose. PCL draws with
  // std::rand(), so the seed goes to std::srand(): not for two registrations at once.
  uint32_t seed = 1;
  // The refinement: point-to-plane ICP on the clouds as given, started from the coarse pose. Its
  // first correspondence distance is raised to refine_start_voxels voxels when that is larger.
  IcpOptions icp;
  // (>= 0; 0 = the ICP's own initial_correspondence_m.)
  double refine_start_voxels = 1.5;
  Status Validate() const;
};

// termination: kConverged when the coarse step found a pose with min_inlier_share and ICP did not
// fail; kFailed when no coarse pose reached the share (the result is then the identity) or ICP
// failed from it (the result is then the coarse pose).
struct GlobalRegistrationSummary : StageSummary {
  GlobalRegistrationSummary() { message = "RegisterGlobally was not called."; }
  double voxel_m = 0;  // the voxel the coarse step used
  int source_points_coarse = 0, target_points_coarse = 0;
  bool coarse_found = false;       // sample consensus returned a pose
  int coarse_samples = 0;          // samples it drew
  int coarse_inliers = 0;          // thinned source points within inlier distance under the coarse pose
  double coarse_inlier_share = 0;  // of the thinned source
  double coarse_fitness = 0;       // EvaluateOverlap on the clouds as given, within icp.max_correspondence_m
  double features_time_s = 0;      // thinning, normals, FPFH
  double coarse_time_s = 0;        // sample consensus
  IcpSummary icp;                  // the refinement
  double fitness = 0;              // final, within icp.max_correspondence_m, clouds as given
  double rmse_m = 0;               // final point-to-point RMSE of those pairs
  std::string BriefReport() const;
};

struct GlobalRegistrationResult {
  RigidTransform target_from_source;                                              // refined
  RigidTransform coarse_target_from_source;                                       // the sample consensus pose
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();  // the ICP's
  GlobalRegistrationSummary summary;
};

// The coarse step's description of one cloud: `cloud` thinned to `voxel_m`, with normals from the
// neighbours within `normal_radius_m` (turned towards the sensor at the origin; a point with fewer
// than 3 is dropped), and each kept point's 33-bin FPFH from the kept points within
// `feature_radius_m`: what pcl::NormalEstimation and pcl::FPFHEstimation give on the thinned cloud.
struct RegistrationFeatures {
  PointCloud cloud;
  std::vector<std::array<float, 33>> fpfh;
};
RegistrationFeatures DescribeForRegistration(const PointCloud& cloud, double voxel_m, double normal_radius_m, double feature_radius_m);

// Aligns `source` onto `target` wherever they start. The target needs normals (the refinement is
// point-to-plane); an empty cloud or a target without normals is an InvalidArgument. A coarse step
// that finds nothing is a kFailed summary with the identity, not an error.
Result<GlobalRegistrationResult> RegisterGlobally(const GlobalRegistrationOptions& options, const PointCloud& source, const PointCloud& target);

}  // namespace hair::fusion
