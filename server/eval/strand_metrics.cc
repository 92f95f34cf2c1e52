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

// Per threshold, the fraction of `from` points with a point of `to` closer than d whose tangent is
// within the angle. Each point looks at its nearest point, then its kNearest nearest, which settle
// it unless all of them are closer than d and none is aligned; only then does it search the whole
// radius (in dense hair a 4 mm ball holds hundreds of points, and searching it for every point and
// threshold took minutes on a full head).
std::vector<double> MatchedFractions(const OrientedPoints& from, const OrientedPoints& to, const NearestPoints& to_tree,
                                     const std::vector<StrandThreshold>& thresholds) {
  constexpr size_t kNearest = 8;
  std::vector<double> out(thresholds.size(), 0.0);
  if (from.points.empty() || to.points.empty()) return out;
  std::vector<float> cos_max, d2_max;
  for (const auto& th : thresholds) {
    cos_max.push_back(float(std::cos(DegToRad(th.angle_deg))));
    d2_max.push_back(float(th.distance_m * th.distance_m));
  }
  std::vector<size_t> matched(thresholds.size(), 0);
  std::vector<uint32_t> near, ball;
  std::vector<float> near_d2;
  std::vector<int> state(thresholds.size());  // per threshold: 1 matched, 0 unmatched, -1 undecided
  for (size_t i = 0; i < from.points.size(); ++i) {
    const Eigen::Vector3f& q = from.points[i];
    const Eigen::Vector3f& tangent = from.tangents[i];
    std::fill(state.begin(), state.end(), -1);
    size_t undecided = thresholds.size();
    // The nearest point, then the kNearest nearest, then the whole ball, until every threshold is decided.
    for (size_t k : {size_t(1), kNearest}) {
      to_tree.KNearest(q, k, &near);
      near_d2.clear();
      for (uint32_t j : near) near_d2.push_back((to.points[j] - q).squaredNorm());
      for (size_t t = 0; t < thresholds.size(); ++t) {
        if (state[t] >= 0) continue;
        bool all_inside = near.size() == k;
        for (size_t n = 0; n < near.size() && state[t] < 0; ++n) {
          if (near_d2[n] >= d2_max[t]) {
            all_inside = false;
          } else if (std::abs(tangent.dot(to.tangents[near[n]])) >= cos_max[t]) {
            state[t] = 1;
          }
        }
        if (state[t] < 0 && !all_inside) state[t] = 0;  // every point within d is among these, none aligned
        if (state[t] >= 0) --undecided;
      }
      if (undecided == 0) break;
    }
    for (size_t t = 0; t < thresholds.size(); ++t) {
      if (state[t] < 0) {
        state[t] = 0;
        to_tree.WithinRadius(q, float(thresholds[t].distance_m), &ball);
        for (uint32_t j : ball)
          if (std::abs(tangent.dot(to.tangents[j])) >= cos_max[t]) {
            state[t] = 1;
            break;
          }
      }
      matched[t] += size_t(state[t]);
    }
  }
  for (size_t t = 0; t < thresholds.size(); ++t) out[t] = double(matched[t]) / double(from.points.size());
  return out;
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
  const std::vector<double> precision = MatchedFractions(e, t, t_tree, o.thresholds), recall = MatchedFractions(t, e, e_tree, o.thresholds);
  for (size_t k = 0; k < o.thresholds.size(); ++k) {
    StrandScore sc;
    sc.threshold = o.thresholds[k];
    sc.precision = precision[k];
    sc.recall = recall[k];
    sc.f1 = sc.precision + sc.recall > 0 ? 2 * sc.precision * sc.recall / (sc.precision + sc.recall) : 0;
    s.scores.push_back(sc);
  }
  s.termination = Termination::kConverged;
  s.message = "scored " + std::to_string(s.scores.size()) + " thresholds";
  s.time_s = watch.ElapsedS();
  return s;
}

}  // namespace hair::eval
