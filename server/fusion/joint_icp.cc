#include "server/fusion/joint_icp.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "common/core/parallel.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/nearest_points.h"

namespace hair::fusion {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// One pair's share of an iteration: the 12x12 normal equations over [target, source] twists
// about the rig centre (rotation scaled to metres), the target-frame information, and counts.
struct PairTerms {
  Eigen::Matrix<double, 12, 12> h = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 1> g = Eigen::Matrix<double, 12, 1>::Zero();
  Mat6 info = Mat6::Zero();  // about the target's origin, in its frame, unweighted by the variance
  double cost = 0;           // sum of w * r^2
  double rmse_m = 0;         // of every pair of points found
  int correspondences = 0;
  bool used = false;
};

// A twist [w * size, v] about c applied on the left: x -> exp(w) (x - c) + c + v.
RigidTransform ApplyTwist(const Vec6& x, const Eigen::Vector3d& c, double size_m, const RigidTransform& t) {
  const Eigen::Vector3d w = x.head<3>() / size_m;
  const double angle = w.norm();
  const Eigen::Matrix3d dr = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  return RigidTransform(Eigen::Matrix3d(dr * t.R()), dr * (t.translation - c) + c + x.tail<3>());
}

// The twist about c that takes `from` to `to` on the left, [w * size, v].
Vec6 TwistBetween(const RigidTransform& from, const RigidTransform& to, const Eigen::Vector3d& c, double size_m) {
  const RigidTransform d = to * from.Inverse();
  const Eigen::AngleAxisd aa(d.R());
  Vec6 x;
  x.head<3>() = aa.angle() * aa.axis() * size_m;
  x.tail<3>() = d * c - c;
  return x;
}

// One pair's terms at the current poses: each source point paired with its nearest target point
// within d, gated by normals, weighed by Tukey's biweight as pairwise ICP weighs its pairs.
PairTerms PairTermsAt(const JointIcpOptions& o, const PointCloud& target, const NearestPoints& tree, const PointCloud& source,
                      const RigidTransform& rig_from_target, const RigidTransform& rig_from_source, const Eigen::Vector3d& c, double size_m,
                      double d) {
  PairTerms pt;
  const RigidTransform a_from_b = rig_from_target.Inverse() * rig_from_source;
  const Eigen::Matrix3f rf = a_from_b.R().cast<float>();
  const Eigen::Vector3f tf = a_from_b.translation.cast<float>();
  const Eigen::Matrix3d ra = rig_from_target.R();
  const double min_cos = std::cos(DegToRad(o.icp.max_normal_angle_deg));
  struct Row {
    double res;
    Eigen::Matrix<double, 12, 1> j;
    Vec6 jt;
  };
  std::vector<Row> rows;
  double sum_r2 = 0;
  uint32_t nearest = 0;
  float dist2 = 0;
  for (size_t i = 0; i < source.size(); ++i) {
    const Eigen::Vector3f p = rf * source.points[i] + tf;  // in the target's frame
    if (!tree.Nearest(p, &nearest, &dist2) || dist2 > d * d) continue;
    const Eigen::Vector3f ns = rf * source.normals[i];
    const Eigen::Vector3f& nq = target.normals[nearest];
    if (ns.dot(nq) < min_cos) continue;  // both face their cameras, so the same side
    Eigen::Vector3d nd = nq.cast<double>();
    if (o.icp.symmetric) {
      const Eigen::Vector3d m = (ns + nq).cast<double>();
      if (m.norm() > 1e-6) nd = m.normalized();
    }
    const Eigen::Vector3d pa = p.cast<double>(), qa = target.points[nearest].cast<double>();
    Row row;
    row.res = (pa - qa).dot(nd);
    // In the rig frame: the source point moves with the source's twist, the target point with the target's.
    const Eigen::Vector3d pr = rig_from_target * pa, qr = rig_from_target * qa, nr = ra * nd;
    row.j.head<3>() = -(qr - c).cross(nr) / size_m;
    row.j.segment<3>(3) = -nr;
    row.j.segment<3>(6) = (pr - c).cross(nr) / size_m;
    row.j.tail<3>() = nr;
    row.jt.head<3>() = pa.cross(nd);
    row.jt.tail<3>() = nd;
    rows.push_back(row);
    sum_r2 += row.res * row.res;
  }
  const int m = int(rows.size());
  pt.correspondences = m;
  if (m < o.icp.min_correspondences) return pt;
  pt.used = true;
  pt.rmse_m = std::sqrt(sum_r2 / m);
  std::vector<double> abs_res(static_cast<size_t>(m));
  for (int q = 0; q < m; ++q) abs_res[size_t(q)] = std::abs(rows[size_t(q)].res);
  const double cut = TukeyCut(abs_res, o.icp.min_robust_scale_m);
  for (const Row& row : rows) {
    const double u = row.res / cut;
    if (std::abs(u) >= 1) continue;
    const double w = (1 - u * u) * (1 - u * u);
    pt.h.selfadjointView<Eigen::Upper>().rankUpdate(row.j, w);
    pt.g += w * row.res * row.j;
    pt.info.selfadjointView<Eigen::Upper>().rankUpdate(row.jt, w);
    pt.cost += w * row.res * row.res;
  }
  pt.h = pt.h.selfadjointView<Eigen::Upper>();
  pt.info = pt.info.selfadjointView<Eigen::Upper>();
  return pt;
}

// A pair's counts, information and ending, once the joint run `s` ended with the search at d.
IcpResult PairResult(const JointIcpOptions& o, const PairTerms& pt, const JointIcpSummary& s, double d) {
  IcpResult r;
  r.summary.iterations = s.iterations;
  r.summary.correspondences = pt.correspondences;
  r.summary.rmse_m = pt.rmse_m;
  if (pt.used) {
    r.information = pt.info / std::max(pt.rmse_m * pt.rmse_m, 1e-12);
    r.summary.termination = s.termination == Termination::kConverged ? Termination::kConverged : Termination::kNoConvergence;
    r.summary.message = "joint ICP " + s.message;
  } else {
    r.summary.termination = Termination::kFailed;
    r.summary.message = "only " + std::to_string(pt.correspondences) + " point pairs within " + std::to_string(d * 1e3) + " mm, at least " +
                        std::to_string(o.icp.min_correspondences) + " needed";
  }
  return r;
}

}  // namespace

Status JointIcpOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(icp.Validate());
  if (fixed_station < 0) return InvalidArgument("joint ICP: fixed_station must be >= 0, got " + std::to_string(fixed_station));
  if (!(prior_rotation_deg > 0) || !(prior_translation_m > 0)) return InvalidArgument("joint ICP: the prior sigmas must be > 0");
  if (!(min_eigen_ratio >= 0 && min_eigen_ratio < 1)) return InvalidArgument("joint ICP: min_eigen_ratio must be in [0, 1), got " + std::to_string(min_eigen_ratio));
  if (!(converged_move_m > 0)) return InvalidArgument("joint ICP: converged_move_m must be > 0, got " + std::to_string(converged_move_m));
  if (threads < 1 || threads > 64) return InvalidArgument("joint ICP: threads must be 1..64, got " + std::to_string(threads));
  return Status::Ok();
}

std::string JointIcpSummary::BriefReport() const {
  std::ostringstream o;
  o << "joint ICP " << TerminationName(termination) << " after " << iterations << " iterations, cost " << initial_cost << " -> " << final_cost
    << ", " << time_s << " s";
  if (termination != Termination::kConverged) o << " (" << message << ")";
  return o.str();
}

Result<JointIcpResult> AlignJointly(const JointIcpOptions& o, const std::vector<PointCloud>& clouds,
                                    const std::vector<std::pair<size_t, size_t>>& pairs, const std::vector<RigidTransform>& initial,
                                    const std::vector<RigidTransform>& prior) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const size_t n = clouds.size();
  if (initial.size() != n || prior.size() != n)
    return InvalidArgument("joint ICP: " + std::to_string(n) + " clouds, " + std::to_string(initial.size()) + " initial poses and " +
                           std::to_string(prior.size()) + " prior poses; expected one of each per cloud");
  if (size_t(o.fixed_station) >= n)
    return InvalidArgument("joint ICP: fixed station " + std::to_string(o.fixed_station) + " of " + std::to_string(n) + " clouds");
  for (size_t i = 0; i < n; ++i)
    if (clouds[i].normals.size() != clouds[i].size())
      return InvalidArgument("joint ICP: cloud " + std::to_string(i) + " has " + std::to_string(clouds[i].normals.size()) + " normals for " +
                             std::to_string(clouds[i].size()) + " points; point-to-plane needs one per point");
  for (const auto& [a, b] : pairs)
    if (a >= n || b >= n || a == b)
      return InvalidArgument("joint ICP: a pair joins clouds " + std::to_string(a) + " and " + std::to_string(b) + " of " + std::to_string(n));

  const Stopwatch watch;
  std::vector<std::unique_ptr<NearestPoints>> trees(n);
  std::vector<PointCloud> sources(n);
  for (size_t i = 0; i < n; ++i) {
    if (clouds[i].size() == 0) continue;
    trees[i] = std::make_unique<NearestPoints>(clouds[i].points);
    sources[i] = ThinCloud(clouds[i], o.icp.source_voxel_m);
  }
  // Free stations: the fixed one has no unknowns; slot[i] is its block, or -1.
  std::vector<int> slot(n, -1);
  int free = 0;
  for (size_t i = 0; i < n; ++i)
    if (int(i) != o.fixed_station) slot[i] = free++;
  // Steps turn about the centre of every source in the rig frame, rotation in metres at its size.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  size_t count = 0;
  for (size_t i = 0; i < n; ++i)
    for (const auto& p : sources[i].points) c += initial[i] * p.cast<double>(), ++count;
  if (count == 0) return InvalidArgument("joint ICP: every cloud is empty");
  c /= double(count);
  double sq = 0;
  for (size_t i = 0; i < n; ++i)
    for (const auto& p : sources[i].points) sq += (initial[i] * p.cast<double>() - c).squaredNorm();
  const double size_m = std::max(1e-3, std::sqrt(sq / double(count)));
  Vec6 prior_w;
  const double sr = DegToRad(o.prior_rotation_deg) * size_m, st = o.prior_translation_m;
  prior_w << 1 / (sr * sr), 1 / (sr * sr), 1 / (sr * sr), 1 / (st * st), 1 / (st * st), 1 / (st * st);

  JointIcpResult result;
  result.rig_from_station = initial;
  std::vector<RigidTransform>& pose = result.rig_from_station;
  std::vector<PairTerms> terms(pairs.size());
  JointIcpSummary& s = result.summary;
  double d = o.icp.initial_correspondence_m;
  for (int it = 1; it <= o.icp.max_iterations; ++it) {
    ParallelFor(pairs.size(), o.threads, [&](size_t k) {
      const auto [a, b] = pairs[k];
      terms[k] = trees[a] && sources[b].size() > 0 ? PairTermsAt(o, clouds[a], *trees[a], sources[b], pose[a], pose[b], c, size_m, d) : PairTerms();
    });
    // Each pair weighs in over its own point-to-plane variance, so that the priors' sigmas mean
    // what they say (the pose graph weighs its edges so).
    const int dim = 6 * free;
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(dim);
    double cost = 0;
    int used = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      const PairTerms& pt = terms[k];
      if (!pt.used) continue;
      ++used;
      const double inv_var = 1 / std::max(pt.rmse_m * pt.rmse_m, 1e-12);
      cost += pt.cost * inv_var;
      const int sl[2] = {slot[pairs[k].first], slot[pairs[k].second]};
      for (int u = 0; u < 2; ++u) {
        if (sl[u] < 0) continue;
        g.segment<6>(6 * sl[u]) += inv_var * pt.g.segment<6>(6 * u);
        for (int v = 0; v < 2; ++v)
          if (sl[v] >= 0) h.block<6, 6>(6 * sl[u], 6 * sl[v]) += inv_var * pt.h.block<6, 6>(6 * u, 6 * v);
      }
    }
    for (size_t i = 0; i < n; ++i) {
      if (slot[i] < 0) continue;
      const Vec6 dev = TwistBetween(prior[i], pose[i], c, size_m);
      h.block<6, 6>(6 * slot[i], 6 * slot[i]) += Mat6(prior_w.asDiagonal());
      g.segment<6>(6 * slot[i]) += prior_w.cwiseProduct(dev);
      cost += dev.dot(prior_w.cwiseProduct(dev));
    }
    s.iterations = it;
    if (it == 1) s.initial_cost = cost;
    s.final_cost = cost;
    if (used == 0) {
      s.termination = Termination::kFailed;
      s.message = "no pair had " + std::to_string(o.icp.min_correspondences) + " point pairs within " + std::to_string(d * 1e3) + " mm";
      break;
    }
    // A step only along the directions the clouds pin down: one they leave open would take a step
    // of noise each iteration, as the pairs found change.
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(h);
    const Eigen::VectorXd lambda = es.eigenvalues();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(dim);
    int open = 0;
    for (int k = 0; k < dim; ++k) {
      if (lambda(k) <= o.min_eigen_ratio * lambda(dim - 1)) {
        ++open;
        continue;
      }
      x -= es.eigenvectors().col(k) * (es.eigenvectors().col(k).dot(g) / lambda(k));
    }
    s.open_directions = open;
    // How far the step moved each station's points (RMS); the largest.
    double max_move_m = 0;
    for (size_t i = 0; i < n; ++i) {
      if (slot[i] < 0) continue;
      const Vec6 xi = x.segment<6>(6 * slot[i]);
      const RigidTransform before = pose[i];
      pose[i] = ApplyTwist(xi, c, size_m, pose[i]);
      double move_sq = 0;
      for (const auto& p : sources[i].points) move_sq += (pose[i] * p.cast<double>() - before * p.cast<double>()).squaredNorm();
      if (sources[i].size() > 0) max_move_m = std::max(max_move_m, std::sqrt(move_sq / double(sources[i].size())));
    }
    const bool at_final = d <= o.icp.max_correspondence_m;
    if (at_final && max_move_m < o.converged_move_m) {
      s.termination = Termination::kConverged;
      s.message = "converged";
      break;
    }
    d = std::max(o.icp.max_correspondence_m, d * o.icp.correspondence_decay);
    if (it == o.icp.max_iterations) {
      s.termination = Termination::kNoConvergence;
      s.message = "reached " + std::to_string(it) + " iterations";
    }
  }
  result.pairs.resize(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    result.pairs[k] = PairResult(o, terms[k], s, d);
    result.pairs[k].target_from_source = pose[pairs[k].first].Inverse() * pose[pairs[k].second];
    result.pairs[k].summary.source_points_used = int(sources[pairs[k].second].size());
    result.pairs[k].summary.time_s = watch.ElapsedS();
  }
  s.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::fusion
