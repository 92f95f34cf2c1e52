#include "server/hair/roots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/ellipsoid.h"
#include "server/hair/smoothing.h"
#include "server/hair/spline.h"

namespace hair::strands {

Status RootOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("root options: " + m); };
  if (!(on_scalp_m >= 0)) return bad("on_scalp_m must be >= 0");
  if (!(direction_arc_m > 0)) return bad("direction_arc_m must be > 0");
  if (!(lead >= 0)) return bad("lead must be >= 0");
  if (!(max_extension_m > 0)) return bad("max_extension_m must be > 0");
  if (!(max_turn_deg >= 0 && max_turn_deg <= 180)) return bad("max_turn_deg must be in [0, 180]");
  if (!(max_inside_m > 0)) return bad("max_inside_m must be > 0");
  if (!(sample_step_m > 0)) return bad("sample_step_m must be > 0");
  return Status::Ok();
}

const char* RootOutcomeName(RootOutcome o) {
  switch (o) {
    case RootOutcome::kOnScalp: return "on scalp";
    case RootOutcome::kExtended: return "extended";
    case RootOutcome::kTrimmed: return "trimmed";
    case RootOutcome::kTooFar: return "too far";
    case RootOutcome::kTurnedAway: return "turned away";
    case RootOutcome::kInside: return "inside";
  }
  return "?";
}

std::string RootSummary::BriefReport() const {
  char buf[400];
  std::snprintf(buf, sizeof(buf),
                "%zu strands -> %zu: %zu on the scalp, %zu extended (median %.1f mm, max %.1f mm), %zu trimmed; unreachable %zu too far, %zu "
                "turned away, %zu inside (%zu dropped); ",
                strands_in, strands_out, on_scalp, extended, median_extension_m * 1e3, max_extension_m * 1e3, trimmed, too_far, turned_away, inside,
                dropped);
  return buf + StageSummary::BriefReport();
}

namespace {

// > 0 outside the ellipsoid, < 0 inside (not a distance).
double Level(const Ellipsoid& e, const Eigen::Vector3d& p) { return ((p - e.centre_m).array() / e.semi_axes_m.array()).square().sum() - 1; }

// The point where the segment a (outside) -> b (inside) crosses the surface, or the reverse.
Eigen::Vector3d Crossing(const Ellipsoid& e, Eigen::Vector3d a, Eigen::Vector3d b) {
  const bool a_out = Level(e, a) > 0;
  for (int it = 0; it < 40; ++it) {
    const Eigen::Vector3d m = 0.5 * (a + b);
    ((Level(e, m) > 0) == a_out ? a : b) = m;
  }
  return 0.5 * (a + b);
}

}  // namespace

RootOutcome AttachRoot(const RootOptions& o, const Ellipsoid& e, std::vector<Eigen::Vector3d>* points, double* extrapolated_m) {
  std::vector<Eigen::Vector3d>& p = *points;
  *extrapolated_m = 0;
  if (p.size() < 2) return RootOutcome::kTooFar;
  const EllipsoidPoint below = NearestOnEllipsoid(e.centre_m, e.semi_axes_m, p[0]);
  const double h = below.signed_distance_m;
  if (std::abs(h) <= o.on_scalp_m) return RootOutcome::kOnScalp;
  if (h < 0) {
    if (-h > o.max_inside_m) return RootOutcome::kInside;
    // Cut where the strand first leaves the scalp.
    for (size_t k = 1; k < p.size(); ++k) {
      if (Level(e, p[k]) <= 0) continue;
      const Eigen::Vector3d x = Crossing(e, p[k - 1], p[k]);
      p.erase(p.begin(), p.begin() + long(k));
      if ((p.front() - x).norm() > 1e-9) p.insert(p.begin(), x);
      return p.size() >= 2 ? RootOutcome::kTrimmed : RootOutcome::kInside;
    }
    return RootOutcome::kInside;
  }
  // The root direction: from the strand toward its root end, over direction_arc_m.
  size_t k = 1;
  double arc = (p[1] - p[0]).norm();
  while (k + 1 < p.size() && arc < o.direction_arc_m) {
    ++k;
    arc += (p[k] - p[k - 1]).norm();
  }
  const Eigen::Vector3d chord = p[0] - p[k];
  if (chord.norm() <= 0) return RootOutcome::kTooFar;
  const Eigen::Vector3d u = chord.normalized();
  if (RadToDeg(std::acos(std::clamp(u.dot(-below.normal), -1.0, 1.0))) > o.max_turn_deg) return RootOutcome::kTurnedAway;
  // A cubic Hermite curve from the root, leaving along u, to the scalp below a point ahead of it,
  // arriving along the scalp's inward normal there; tangents scaled by the chord.
  const EllipsoidPoint end = NearestOnEllipsoid(e.centre_m, e.semi_axes_m, p[0] + o.lead * h * u);
  const Eigen::Vector3d q = end.point, t1 = -end.normal;
  const double scale = (q - p[0]).norm();
  auto curve = [&](double t) {
    const double t2 = t * t, t3 = t2 * t;
    return (2 * t3 - 3 * t2 + 1) * p[0] + (t3 - 2 * t2 + t) * scale * u + (-2 * t3 + 3 * t2) * q + (t3 - t2) * scale * t1;
  };
  // Dense samples, stopped where the curve first reaches the scalp (it may graze it early).
  const int n = 256;
  std::vector<Eigen::Vector3d> c{p[0]};
  for (int i = 1; i <= n; ++i) {
    const Eigen::Vector3d x = curve(double(i) / n);
    if (i == n || Level(e, x) <= 0) {
      c.push_back(i == n ? q : Crossing(e, c.back(), x));
      break;
    }
    c.push_back(x);
  }
  const double length = PolylineLength(c);
  if (length > o.max_extension_m) return RootOutcome::kTooFar;
  // Root first: the curve reversed, resampled to the step, without the old root (kept in p).
  std::reverse(c.begin(), c.end());
  const int count = std::max(2, int(std::ceil(length / o.sample_step_m)) + 1);
  std::vector<Eigen::Vector3d> ext = ResampleByArcLength(c, count);
  ext.pop_back();
  p.insert(p.begin(), ext.begin(), ext.end());
  *extrapolated_m = length;
  return RootOutcome::kExtended;
}

Result<RootResult> AttachRoots(const RootOptions& o, const std::vector<Strand>& strands, const Ellipsoid& scalp) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (!(scalp.semi_axes_m.minCoeff() > 0)) return InvalidArgument("roots: the scalp's semi-axes must be > 0");
  RootResult result;
  RootSummary& sum = result.summary;
  std::vector<double> lengths;
  for (size_t i = 0; i < strands.size(); ++i) {
    ++sum.strands_in;
    std::vector<Eigen::Vector3d> p;
    for (const auto& q : strands[i].points) {
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
        return InvalidArgument("roots: strand " + std::to_string(i) + " has a non-finite point");
      const Eigen::Vector3d x(q[0], q[1], q[2]);
      if (p.empty() || (x - p.back()).norm() > 1e-9) p.push_back(x);
    }
    double extrapolated = 0;
    const RootOutcome out = AttachRoot(o, scalp, &p, &extrapolated);
    bool reachable = true;
    switch (out) {
      case RootOutcome::kOnScalp: ++sum.on_scalp; break;
      case RootOutcome::kExtended: ++sum.extended, lengths.push_back(extrapolated); break;
      case RootOutcome::kTrimmed: ++sum.trimmed; break;
      case RootOutcome::kTooFar: ++sum.too_far, reachable = false; break;
      case RootOutcome::kTurnedAway: ++sum.turned_away, reachable = false; break;
      case RootOutcome::kInside: ++sum.inside, reachable = false; break;
    }
    if (!reachable && o.drop_unreachable) {
      ++sum.dropped;
      continue;
    }
    result.strands.push_back(reachable ? ToStrand(p) : strands[i]);
    result.source.push_back(i);
    result.outcome.push_back(out);
    result.extrapolated_root_m.push_back(extrapolated);
  }
  if (!lengths.empty()) {
    std::sort(lengths.begin(), lengths.end());
    sum.median_extension_m = lengths[lengths.size() / 2];
    sum.max_extension_m = lengths.back();
  }
  sum.strands_out = result.strands.size();
  sum.termination = Termination::kConverged;
  sum.message = "attached " + std::to_string(sum.on_scalp + sum.extended + sum.trimmed) + " of " + std::to_string(sum.strands_in) + " roots";
  sum.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::strands
