#include "server/eval/root_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/core/stopwatch.h"
#include "common/geometry/ellipsoid.h"
#include "common/geometry/nearest_points.h"
#include "server/eval/strand_metrics.h"

namespace hair::eval {

Status RootMetricsOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("root metrics: " + m); };
  if (!(on_scalp_m > 0)) return bad("on_scalp_m must be > 0");
  if (!(match_distance_m > 0)) return bad("match_distance_m must be > 0");
  if (!(root_arc_m > 0)) return bad("root_arc_m must be > 0");
  if (!(truth_step_m > 0)) return bad("truth_step_m must be > 0");
  return Status::Ok();
}

std::string RootMetricsSummary::BriefReport() const {
  char buf[512];
  const double n = strands ? double(strands) : 1.0;
  std::snprintf(buf, sizeof(buf),
                "%zu roots: %.1f%% on the scalp (<= 2 mm), %.1f%% <= 5 mm, %.1f%% <= 1 cm, %.1f%% inside; median distance %.1f mm; "
                "%zu matched a true strand, %zu of them its root (median %.1f mm down it), %zu run tip to root, %zu strands end at a true root",
                strands, 100.0 * double(on_scalp) / n, 100.0 * double(within_5mm) / n, 100.0 * double(within_10mm) / n, 100.0 * double(inside) / n,
                distance_percentiles_mm.size() > 2 ? distance_percentiles_mm[2] : 0.0, matched, true_roots, median_root_arc_mm, reversed,
                tip_at_true_root);
  return buf;
}

namespace {

Eigen::Vector3d P(const std::array<float, 3>& p) { return {p[0], p[1], p[2]}; }

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

Result<RootMetricsResult> ScoreRoots(const RootMetricsOptions& o, const std::vector<Strand>& estimate, const std::vector<Strand>& truth,
                                     const TruthHead& head) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (!(head.semi_axes_m.minCoeff() > 0)) return InvalidArgument("root metrics: the true head's semi-axes must be > 0");
  RootMetricsResult result;
  RootMetricsSummary& sum = result.summary;

  // The true strands' points, each with its strand, arc length from the root and tangent.
  std::vector<Eigen::Vector3f> cloud, tangent;
  std::vector<uint32_t> owner;
  std::vector<float> arc;
  std::vector<double> truth_root_abs;
  for (size_t t = 0; t < truth.size(); ++t) {
    const Strand r = ResampleStrand(truth[t], o.truth_step_m);
    if (r.points.size() < 2) continue;
    truth_root_abs.push_back(std::abs(NearestOnEllipsoid(head.centre_m, head.semi_axes_m, P(r.points[0])).signed_distance_m));
    double s = 0;
    for (size_t k = 0; k < r.points.size(); ++k) {
      if (k > 0) s += (P(r.points[k]) - P(r.points[k - 1])).norm();
      const Eigen::Vector3d d = P(r.points[std::min(k + 1, r.points.size() - 1)]) - P(r.points[k == 0 ? 0 : k - 1]);
      cloud.push_back(P(r.points[k]).cast<float>());
      tangent.push_back(d.normalized().cast<float>());
      owner.push_back(uint32_t(t));
      arc.push_back(float(s));
    }
  }
  sum.truth_root_p95_abs_mm = 1e3 * Percentile(truth_root_abs, 0.95);
  const NearestPoints tree(cloud);
  const float match2 = float(o.match_distance_m * o.match_distance_m);
  auto match = [&](const Eigen::Vector3d& p, uint32_t* index) {
    float d2 = 0;
    return tree.Nearest(p.cast<float>(), index, &d2) && d2 <= match2;
  };

  std::vector<double> arcs;
  for (const Strand& s : estimate) {
    if (s.points.size() < 2) continue;
    ++sum.strands;
    const Eigen::Vector3d root = P(s.points.front()), tip = P(s.points.back());
    const double d = NearestOnEllipsoid(head.centre_m, head.semi_axes_m, root).signed_distance_m;
    result.distance_m.push_back(d);
    if (std::abs(d) <= o.on_scalp_m) ++sum.on_scalp;
    if (std::abs(d) <= 0.005) ++sum.within_5mm;
    if (std::abs(d) <= 0.010) ++sum.within_10mm;
    if (std::abs(d) <= 0.020) ++sum.within_20mm;
    if (d < -o.on_scalp_m) ++sum.inside;
    uint32_t i = 0;
    double root_arc = -1;
    if (match(root, &i)) {
      ++sum.matched;
      root_arc = arc[i];
      arcs.push_back(root_arc);
      if (root_arc <= o.root_arc_m) ++sum.true_roots;
      // The strand's direction over its first few millimetres against the true strand's.
      size_t k = 1;
      while (k + 1 < s.points.size() && (P(s.points[k]) - root).norm() < 0.003) ++k;
      const Eigen::Vector3d dir = P(s.points[k]) - root;
      if (dir.norm() > 0 && dir.normalized().dot(tangent[i].cast<double>()) < 0) ++sum.reversed;
    }
    result.root_arc_m.push_back(root_arc);
    if (match(tip, &i) && arc[i] <= o.root_arc_m) ++sum.tip_at_true_root;
  }
  for (int q : sum.percentiles) sum.distance_percentiles_mm.push_back(1e3 * Percentile(result.distance_m, q / 100.0));
  sum.median_root_arc_mm = 1e3 * Percentile(arcs, 0.5);
  sum.termination = Termination::kConverged;
  sum.message = "scored " + std::to_string(sum.strands) + " roots";
  sum.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::eval

namespace hair::eval {

Strand DropRootArc(const Strand& s, double arc_m) {
  if (arc_m <= 0 || s.points.size() < 2) return s;
  Strand out;
  double at = 0;
  for (size_t k = 1; k < s.points.size(); ++k) {
    const Eigen::Vector3d a = P(s.points[k - 1]), b = P(s.points[k]);
    const double len = (b - a).norm();
    if (out.points.empty() && at + len > arc_m) {
      const Eigen::Vector3d c = a + (b - a) * ((arc_m - at) / len);
      out.points.push_back({float(c.x()), float(c.y()), float(c.z())});
    }
    if (!out.points.empty()) out.points.push_back(s.points[k]);
    at += len;
  }
  if (out.points.size() < 2) out.points.clear();
  return out;
}

}  // namespace hair::eval
