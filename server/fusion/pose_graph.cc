#include "server/fusion/pose_graph.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <array>
#include <functional>
#include <sstream>

#include "common/core/clock.h"
#include "common/core/pose6.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"

namespace hair::fusion {
namespace {

// r = L^T [log(R_e), t_e], with E = (T_target^-1 T_source) * M^-1, the edge's left error in the
// target frame, and L L^T = information.
struct EdgeCost {
  EdgeCost(const RigidTransform& m, const Eigen::Matrix<double, 6, 6>& sqrt_info) : sqrt_info_(sqrt_info) {
    const Eigen::Matrix3d rm_t = m.R().transpose();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rm_t_[3 * c + r] = rm_t(r, c);  // column-major for ceres
    const Eigen::Vector3d tm = m.translation;
    for (int k = 0; k < 3; ++k) tm_[k] = tm[k];
  }
  template <typename T>
  bool operator()(const T* target, const T* source, T* residual) const {
    T ri[9], rj[9], rm_t[9];
    ceres::AngleAxisToRotationMatrix(target, ri);  // column-major
    ceres::AngleAxisToRotationMatrix(source, rj);
    for (int k = 0; k < 9; ++k) rm_t[k] = T(rm_t_[k]);
    using M3 = Eigen::Matrix<T, 3, 3>;
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const M3> Ri(ri), Rj(rj), RmT(rm_t);
    const V3 ti(target[3], target[4], target[5]), tj(source[3], source[4], source[5]);
    const V3 tm{T(tm_[0]), T(tm_[1]), T(tm_[2])};
    const M3 rp = Ri.transpose() * Rj;
    const V3 tp = Ri.transpose() * (tj - ti);
    const M3 re = rp * RmT;
    const V3 te = tp - re * tm;
    T w[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(re.data()), w);
    Eigen::Matrix<T, 6, 1> e;
    e << w[0], w[1], w[2], te[0], te[1], te[2];
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_info_.cast<T>() * e;
    return true;
  }
  Eigen::Matrix<double, 6, 6> sqrt_info_;
  double rm_t_[9];
  double tm_[3];
};

// Holds a node near its start: [log(R0^T R) / sigma_r, (t - t0) / sigma_t].
struct PriorCost {
  PriorCost(const Pose6& start, double sigma_r, double sigma_t) : sigma_r_(sigma_r), sigma_t_(sigma_t) {
    ceres::AngleAxisToRotationMatrix(start.data(), r0_);
    for (int k = 0; k < 3; ++k) t0_[k] = start[3 + k];
  }
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    T r[9];
    ceres::AngleAxisToRotationMatrix(pose, r);
    using M3 = Eigen::Matrix<T, 3, 3>;
    Eigen::Map<const M3> R(r);
    M3 R0;
    for (int k = 0; k < 9; ++k) R0.data()[k] = T(r0_[k]);
    const M3 d = R0.transpose() * R;
    T w[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(d.data()), w);
    for (int k = 0; k < 3; ++k) residual[k] = w[k] / T(sigma_r_), residual[3 + k] = (pose[3 + k] - T(t0_[k])) / T(sigma_t_);
    return true;
  }
  double r0_[9];
  double t0_[3];
  double sigma_r_, sigma_t_;
};

}  // namespace

Status PoseGraphOptions::Validate() const {
  if (fixed_node < 0) return InvalidArgument("pose graph: fixed_node must be >= 0");
  if (!(prior_rotation_deg > 0) || !(prior_translation_m > 0)) return InvalidArgument("pose graph: the prior sigmas must be > 0");
  if (max_iterations < 1) return InvalidArgument("pose graph: max_iterations must be >= 1");
  return Status::Ok();
}

std::string PoseGraphSummary::BriefReport() const {
  std::ostringstream o;
  o << "pose graph " << (converged() ? "converged" : "did not converge") << " in " << iterations << " iterations, cost " << initial_cost << " -> "
    << final_cost << ", " << time_s << " s";
  if (!converged()) o << " (" << message << ")";
  return o.str();
}

Result<PoseGraphResult> OptimizePoseGraph(const PoseGraphOptions& o, const std::vector<RigidTransform>& initial,
                                          const std::vector<PoseGraphEdge>& edges) {
  return OptimizePoseGraph(o, initial, edges, initial);
}

Result<PoseGraphResult> OptimizePoseGraph(const PoseGraphOptions& o, const std::vector<RigidTransform>& initial,
                                          const std::vector<PoseGraphEdge>& edges, const std::vector<RigidTransform>& prior) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const int n = int(initial.size());
  if (prior.size() != initial.size())
    return InvalidArgument("pose graph: " + std::to_string(prior.size()) + " prior poses for " + std::to_string(n) + " nodes");
  if (o.fixed_node >= n) return InvalidArgument("pose graph: fixed node " + std::to_string(o.fixed_node) + " of " + std::to_string(n) + " nodes");
  // Every node must reach the fixed one through the edges.
  std::vector<int> group(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) group[size_t(i)] = i;
  std::function<int(int)> find = [&](int i) { return group[size_t(i)] == i ? i : group[size_t(i)] = find(group[size_t(i)]); };
  for (const auto& e : edges) {
    if (e.target < 0 || e.target >= n || e.source < 0 || e.source >= n || e.target == e.source)
      return InvalidArgument("pose graph: an edge joins nodes " + std::to_string(e.target) + " and " + std::to_string(e.source) + " of " +
                             std::to_string(n));
    group[size_t(find(e.target))] = find(e.source);
  }
  for (int i = 0; i < n; ++i)
    if (find(i) != find(o.fixed_node)) return InvalidArgument("pose graph: node " + std::to_string(i) + " has no edge path to the fixed node");

  const Stopwatch watch;
  std::vector<Pose6> poses(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) poses[size_t(i)] = ToPose6(initial[size_t(i)]);
  ceres::Problem problem;
  for (const auto& e : edges) {
    Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(e.information);
    if (llt.info() != Eigen::Success) return InvalidArgument("pose graph: an edge's information matrix is not positive definite");
    const Eigen::Matrix<double, 6, 6> sqrt_info = llt.matrixL().transpose();
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgeCost, 6, 6, 6>(new EdgeCost(e.target_from_source, sqrt_info)), nullptr,
                             poses[size_t(e.target)].data(), poses[size_t(e.source)].data());
  }
  for (int i = 0; i < n; ++i) {
    if (i == o.fixed_node) continue;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 6, 6>(
                                 new PriorCost(ToPose6(prior[size_t(i)]), DegToRad(o.prior_rotation_deg), o.prior_translation_m)),
                             nullptr, poses[size_t(i)].data());
  }
  problem.SetParameterBlockConstant(poses[size_t(o.fixed_node)].data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);

  PoseGraphResult out;
  out.summary.termination = cs.termination_type == ceres::CONVERGENCE      ? Termination::kConverged
                            : cs.termination_type == ceres::NO_CONVERGENCE ? Termination::kNoConvergence
                                                                           : Termination::kFailed;
  out.summary.message = cs.message;
  out.summary.iterations = int(cs.iterations.size());
  out.summary.initial_cost = cs.initial_cost;
  out.summary.final_cost = cs.final_cost;
  out.summary.time_s = watch.ElapsedS();
  for (const auto& p : poses) out.rig_from_node.push_back(FromPose6(p));
  return out;
}

}  // namespace hair::fusion
