// Point-to-plane ICP between two clouds (thesis §3.2.3) and the overlap score that decides
// whether a refinement is kept.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"

namespace hair::fusion {

struct IcpOptions {
  // Correspondences farther apart than this at the end are dropped, metres (> 0).
  double max_correspondence_m = 0.01;
  // The distance the search starts from, metres (>= max_correspondence_m). It shrinks by
  // `correspondence_decay` per iteration down to max_correspondence_m, so a start a few
  // centimetres off still finds its way without letting far pairs pull at the end.
  double initial_correspondence_m = 0.05;
  // Factor per iteration, (0, 1].
  double correspondence_decay = 0.7;
  // The source is thinned to one point per voxel of this side before matching, metres (0 = every point).
  double source_voxel_m = 0.004;
  // Pairs whose normals differ by more than this are dropped, degrees (needs source normals; 0..90).
  // Normals must face the same side: a surface's front and back never pair.
  double max_normal_angle_deg = 60;
  // Point-to-plane along the mean of the two points' normals (the symmetric objective,
  // Rusinkiewicz 2019) instead of the target's alone, when the source has normals: each depth
  // camera's normals lean its own way on a surface seen obliquely, and the mean leans neither.
  bool symmetric = false;
  // Stop when an update rotates less than this and moves less than min_translation_step_m,
  // once the search distance has reached max_correspondence_m.
  double min_rotation_step_deg = 1e-3;
  double min_translation_step_m = 1e-5;
  // Pairs are weighed by Tukey's biweight, cut at 4.685 robust sigmas of the point-to-plane
  // residuals but never closer than this, metres (> 0; about three times the depth noise).
  double min_robust_scale_m = 0.003;
  // Directions of the step whose curvature is below this share of the largest are not moved
  // along (rotation measured in metres at the source's size), [0, 1): where the surfaces do not
  // pin the pose down, it stays where it started instead of following noise. When the first
  // run ends with such directions, ICP runs again from the start with them held throughout.
  double min_eigen_ratio = 0.01;
  // At most this many Gauss-Newton steps (>= 1).
  int max_iterations = 60;
  // Fewer pairs than this is a failed alignment (>= 6).
  int min_correspondences = 30;
  Status Validate() const;
};

// The defaults with the symmetric objective.
inline IcpOptions SymmetricIcp() {
  IcpOptions o;
  o.symmetric = true;
  return o;
}

// The fusion stage's ICP: symmetric, with pairs no farther apart than 5 mm at the end. A Kinect's
// pixels are 2 mm apart at the rig's 1.2 m, so a point of the overlap has a partner about that
// close. The farther pairs lie mostly at the overlap's edges, where the target's tangent plane
// curves away from a round head and pulls every such pair the same way. From a rig moved
// 1 deg / 1 cm, joint ICP brought the fused cloud to 1.26x and 1.14x the calibrated rig's RMS
// (rig seeds 1 and 2) with 1 cm, 1.18x and 1.10x with 5 mm, 1.13x and 1.08x with 3 mm. But 3 mm
// let the refinement from the true rig of the wig scene, whose head form shows little bare
// surface, slide 13 mm about the form while its overlap grew.
inline IcpOptions FusionIcp() {
  IcpOptions o = SymmetricIcp();
  o.max_correspondence_m = 0.005;
  return o;
}

// Where Tukey's biweight cuts point-to-plane residuals: 4.685 robust sigmas (1.4826 times the
// median of the absolute residuals), never closer than min_scale_m. Reorders abs_residuals; an
// empty list gives min_scale_m.
double TukeyCut(std::vector<double>& abs_residuals, double min_scale_m);

// termination: kConverged when a step fell below the thresholds, kNoConvergence after
// max_iterations, kFailed on too few pairs.
struct IcpSummary : StageSummary {
  IcpSummary() { message = "AlignPointToPlane was not called."; }
  int iterations = 0;       // of both runs, when there were two
  int correspondences = 0;  // in the last iteration, of the thinned source
  int source_points_used = 0;
  int degenerate_directions = 0;  // directions held where they started (the second run's)
  double rmse_m = 0;              // point-to-plane, last iteration's inliers
  std::string BriefReport() const;
};

struct IcpResult {
  RigidTransform target_from_source;
  // J^T J of the last iteration, for a left perturbation [rotation, translation] in the target
  // frame, divided by the point-to-plane variance: the information a pose graph weighs this edge with.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  IcpSummary summary;
};

// Aligns `source` onto `target`. The target needs normals; source normals, when present, gate
// the pairs by angle. An empty cloud or a target without normals is an InvalidArgument; too
// few pairs is a kFailed summary, not an error.
Result<IcpResult> AlignPointToPlane(const IcpOptions& options, const PointCloud& source, const PointCloud& target,
                                    const RigidTransform& initial_target_from_source);

// How well two clouds overlap under a transform: the share of source points with a target point
// within max_correspondence_m, and the point-to-point RMSE of those.
struct OverlapScore {
  double fitness = 0;
  double rmse_m = 0;
  size_t inliers = 0;
};

// A kd-tree over a target that many sources are scored against.
class OverlapScorer {
 public:
  explicit OverlapScorer(const PointCloud& target);
  ~OverlapScorer();
  OverlapScorer(const OverlapScorer&) = delete;
  OverlapScorer& operator=(const OverlapScorer&) = delete;
  OverlapScore Score(const PointCloud& source, const RigidTransform& target_from_source, double max_correspondence_m) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One real point per voxel, the one nearest the voxel's centre (PCL UniformSampling); the cloud
// itself for voxel_m <= 0.
PointCloud ThinCloud(const PointCloud& cloud, double voxel_m);

// Normals for an unorganised cloud from its `neighbours` nearest points (PCL NormalEstimation),
// turned towards `viewpoint` (a scan's sensor origin). Returns the cloud with normals.
PointCloud WithNormals(const PointCloud& cloud, int neighbours, const Eigen::Vector3f& viewpoint = Eigen::Vector3f::Zero());

OverlapScore EvaluateOverlap(const PointCloud& source, const PointCloud& target, const RigidTransform& target_from_source,
                             double max_correspondence_m);

}  // namespace hair::fusion
