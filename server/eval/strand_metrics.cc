#include "server/eval/strand_metrics.h"

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/nearest_points.h"

#include <cmath>
#include <cstdio>

namespace hair::eval {

Status StrandMetricsOptions::Validate() const {
  if (thresholds.empty()) return InvalidArgument("strand metrics: give at least one threshold");
  for (const auto& t : thresholds)
    if (t.distance_m <= 0 || t.angle_deg <= 0 || t.angle_deg > 90)
      return InvalidArgument("strand metrics: thresholds need d > 0 and 0 < angle <= 90 deg");
  if (resample_step_m <= 0 || resample_step_m > 0.01) return InvalidArgument("strand metrics: resample_step_m must be in (0, 10 mm]");
  return Status::Ok();
}

std::string StrandMetricsSummary::BriefReport() const {
  std::string s = std::to_string(estimate_strands) + " vs " + std::to_string(truth_strands) + " strands:";
  for (const auto& sc : scores) {
    char buf[120];
    std::snprintf(buf, sizeof(buf), " (%.0f mm, %.0f deg) P %.3f R %.3f F1 %.3f;", sc.threshold.distance_m * 1e3, sc.threshold.angle_deg,
                  sc.precision, sc.recall, sc.f1);
    s += buf;
  }
  if (!converged()) s += " " + StageSummary::BriefReport();
  return s;
}

Strand ResampleStrand(const Strand& s, double step) {
  Strand out;
  if (s.points.empty()) return out;
  out.points.push_back(s.points[0]);
  double carry = 0;  // arc length since the last emitted point
  for (size_t k = 1; k < s.points.size(); ++k) {
    Eigen::Vector3d a(s.points[k - 1][0], s.points[k - 1][1], s.points[k - 1][2]), b(s.points[k][0], s.points[k][1], s.points[k][2]);
    double len = (b - a).norm();
    double pos = step - carry;
    while (pos <= len) {
      Eigen::Vector3d q = a + (b - a) * (pos / len);
      out.points.push_back({float(q.x()), float(q.y()), float(q.z())});
      pos += step;
    }
    carry = len - (pos - step);
  }
  if (carry > 1e-9 && s.points.size() > 1) out.points.push_back(s.points.back());
  return out;
}

namespace {

struct OrientedPoints {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> tangents;
};

OrientedPoints Orient(const std::vector<Strand>& strands, double step) {
  OrientedPoints o;
  for (const Strand& raw : strands) {
    Strand s = ResampleStrand(raw, step);
    const size_t n = s.points.size();
    if (n < 2) continue;
    for (size_t i = 0; i < n; ++i) {
      const auto& a = s.points[i == 0 ? 0 : i - 1];
      const auto& b = s.points[i + 1 == n ? n - 1 : i + 1];
      Eigen::Vector3f t(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
      o.points.emplace_back(s.points[i][0], s.points[i][1], s.points[i][2]);
      o.tangents.push_back(t.norm() > 0 ? t.normalized() : Eigen::Vector3f::UnitX());
    }
  }
  return o;
}

// Fraction of `from` points with a point of `to` within d whose tangent is within the angle.
double MatchedFraction(const OrientedPoints& from, const OrientedPoints& to, const NearestPoints& to_tree, const StrandThreshold& th) {
  if (from.points.empty()) return 0;
  if (to.points.empty()) return 0;
  const float cos_max = float(std::cos(DegToRad(th.angle_deg)));
  size_t matched = 0;
  std::vector<uint32_t> idx;
  for (size_t i = 0; i < from.points.size(); ++i) {
    to_tree.WithinRadius(from.points[i], float(th.distance_m), &idx);
    for (uint32_t j : idx) {
      if (std::abs(from.tangents[i].dot(to.tangents[size_t(j)])) >= cos_max) {
        ++matched;
        break;
      }
    }
  }
  return double(matched) / double(from.points.size());
}

}  // namespace

Result<StrandMetricsSummary> CompareStrands(const StrandMetricsOptions& o, const std::vector<Strand>& est, const std::vector<Strand>& truth) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  OrientedPoints e = Orient(est, o.resample_step_m), t = Orient(truth, o.resample_step_m);
  if (t.points.empty()) return InvalidArgument("strand metrics: the true strands hold no segment");
  StrandMetricsSummary s;
  s.estimate_points = e.points.size();
  s.truth_points = t.points.size();
  s.estimate_strands = est.size();
  s.truth_strands = truth.size();
  const NearestPoints t_tree(t.points), e_tree(e.points);
  for (const auto& th : o.thresholds) {
    StrandScore sc;
    sc.threshold = th;
    sc.precision = MatchedFraction(e, t, t_tree, th);
    sc.recall = e.points.empty() ? 0 : MatchedFraction(t, e, e_tree, th);
    sc.f1 = sc.precision + sc.recall > 0 ? 2 * sc.precision * sc.recall / (sc.precision + sc.recall) : 0;
    s.scores.push_back(sc);
  }
  s.termination = Termination::kConverged;
  s.message = "scored " + std::to_string(s.scores.size()) + " thresholds";
  s.time_s = watch.ElapsedS();
  return s;
}

}  // namespace hair::eval
