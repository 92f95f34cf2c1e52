// A pose graph over the stations (Ceres) that makes the pairwise ICP results agree around the
// loop: every edge weighs its relative pose by the ICP's information, every free node is held
// loosely to its calibrated pose.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"

namespace hair::fusion {

struct PoseGraphEdge {
  int target = 0;  // node indices
  int source = 0;
  RigidTransform target_from_source;
  // For a left perturbation [rotation, translation] in the target frame (IcpResult::information).
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

struct PoseGraphOptions {
  // The node held fixed (the gauge), an index into the poses.
  int fixed_node = 0;
  // How far the other nodes may leave their starting poses before a prior pulls, one sigma:
  // degrees and metres (> 0). Loose: it only decides directions the clouds leave open.
  double prior_rotation_deg = 2.0;
  double prior_translation_m = 0.02;
  int max_iterations = 100;
  Status Validate() const;
};

// termination: Ceres' own, kConverged, kNoConvergence (out of iterations) or kFailed.
struct PoseGraphSummary : StageSummary {
  PoseGraphSummary() { message = "OptimizePoseGraph was not called."; }
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  std::string BriefReport() const;
};

struct PoseGraphResult {
  std::vector<RigidTransform> rig_from_node;
  PoseGraphSummary summary;
};

// An edge naming a node that does not exist, or a graph whose nodes the edges do not all
// connect to the fixed node, is an InvalidArgument. The priors hold the nodes near their starts.
Result<PoseGraphResult> OptimizePoseGraph(const PoseGraphOptions& options, const std::vector<RigidTransform>& initial_rig_from_node,
                                          const std::vector<PoseGraphEdge>& edges);
// The same, starting from `initial_rig_from_node` with the priors about `prior_rig_from_node`
// (one per node: a refinement that iterates starts each pass where the last ended, and keeps
// holding the stations to the calibration it was given). A size mismatch is an InvalidArgument.
Result<PoseGraphResult> OptimizePoseGraph(const PoseGraphOptions& options, const std::vector<RigidTransform>& initial_rig_from_node,
                                          const std::vector<PoseGraphEdge>& edges, const std::vector<RigidTransform>& prior_rig_from_node);

}  // namespace hair::fusion
