// Joint ICP: every station's pose refined at once, over the point-to-plane residuals of every
// overlapping pair, with each free station held loosely to its calibrated pose.
//
// Pairwise ICP and a pose graph (pose_graph.h) make the same poses agree in two steps, and on a
// head, which is nearly a surface of revolution, each pair leaves a turn about the head nearly
// open: the pair then reports what it was started from, and the graph moves a station a few per
// cent of the way a pass. One Gauss-Newton over all the stations sees every pair's constraint on
// a station together, so it reaches the common optimum in one run.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/fusion/icp.h"

namespace hair::fusion {

struct JointIcpOptions {
  // The pair search, the normal gate, the symmetric objective, the robust weights, the step
  // thresholds, the iterations and the fewest pairs: as in pairwise ICP. Its min_eigen_ratio is
  // not used.
  IcpOptions icp = FusionIcp();
  // Directions of the joint step (every free station's twist about the rig centre, rotation in
  // metres at the clouds' size) whose curvature, priors included, is below this share of the
  // largest are not moved along, [0, 1). Lower than pairwise ICP's 1 %: one pair's weak
  // direction is mostly pinned by another pair, and what is left open is the turn of the whole
  // ring about the head, a few 1e-4 of the largest.
  double min_eigen_ratio = 1e-3;
  // The run ends once a step, with the search at its final distance, moves no station's points by
  // more than this (RMS), metres (> 0). Pairs enter and leave the final distance from step to
  // step, so the poses settle to within a few hundredths of a millimetre, not to zero.
  double converged_move_m = 5e-5;
  // The station held fixed (the gauge), an index into the clouds.
  int fixed_station = 0;
  // How far the other stations may leave their calibrated poses before the prior pulls, one
  // sigma, degrees and metres (> 0): a loose hold, as the pose graph's.
  double prior_rotation_deg = 2.0;
  double prior_translation_m = 0.02;
  // Stations' pairs are searched on this many threads, 1..64.
  int threads = 2;
  Status Validate() const;
};

// termination: kConverged when a step moved no station's points past converged_move_m once the
// search reached its final distance, kNoConvergence after icp.max_iterations, kFailed when in the
// last iteration no pair had icp.min_correspondences pairs of points.
struct JointIcpSummary : StageSummary {
  JointIcpSummary() { message = "AlignJointly was not called."; }
  int iterations = 0;
  int open_directions = 0;  // of the last step, held where they were (see JointIcpOptions::icp)
  // Robust point-to-plane cost (each pair's residuals over its RMSE, squared) plus the priors',
  // at the first and the last iteration.
  double initial_cost = 0, final_cost = 0;
  std::string BriefReport() const;
};

struct JointIcpResult {
  std::vector<RigidTransform> rig_from_station;
  // Per pair, in the order given: the relative pose at the end, the information of its last
  // iteration (IcpResult's convention: a left perturbation of target_from_source in the target
  // frame, over the pair's point-to-plane variance) and its own counts.
  std::vector<IcpResult> pairs;
  JointIcpSummary summary;
};

// Refines `initial` (rig_from_station per cloud) over `pairs` (target, source indices into
// `clouds`; each cloud in its station's frame, with normals), holding each free station to
// `prior`. Clouds, poses and priors of different counts, a cloud without normals, a pair naming
// a cloud that does not exist or one cloud twice, or a fixed station out of range is an
// InvalidArgument.
Result<JointIcpResult> AlignJointly(const JointIcpOptions& options, const std::vector<PointCloud>& clouds,
                                    const std::vector<std::pair<size_t, size_t>>& pairs, const std::vector<RigidTransform>& initial,
                                    const std::vector<RigidTransform>& prior);

}  // namespace hair::fusion
