#include "server/hair/roots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

#include "common/core/parallel.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/ellipsoid.h"
#include "common/geometry/nearest_points.h"
#include "server/hair/smoothing.h"
#include "server/hair/spline.h"

namespace hair::strands {

Status RootOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("root options: " + m); };
  if (!(on_scalp_m >= 0)) return bad("on_scalp_m must be >= 0");
  if (!(direction_arc_m > 0)) return bad("direction_arc_m must be > 0");
  if (!(lead >= 0)) return bad("lead must be >= 0");
  if (!(flow_radius_m > 0)) return bad("flow_radius_m must be > 0");
  if (flow_samples < 1 || flow_samples > 1000) return bad("flow_samples must be 1..1000");
  if (threads < 1 || threads > 64) return bad("threads must be 1..64");
  if (!(min_descent_deg >= 0 && min_descent_deg <= 90)) return bad("min_descent_deg must be in [0, 90]");
  if (!(flow_follow > 0 && flow_follow <= 1)) return bad("flow_follow must be in (0, 1]");
  if (!(max_extension_m > 0)) return bad("max_extension_m must be > 0");
  if (!(max_turn_deg >= 0 && max_turn_deg <= 180)) return bad("max_turn_deg must be in [0, 180]");
  if (!(max_inside_m > 0)) return bad("max_inside_m must be > 0");
  if (!(sample_step_m > 0)) return bad("sample_step_m must be > 0");
  return Status::Ok();
}

const char* RootPathName(RootPath p) { return p == RootPath::kFlow ? "flow" : "curve"; }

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

// kCurve: a cubic Hermite curve from the root p0, leaving along u, to the scalp below a point
// ahead of it, arriving along the scalp's inward normal there; tangents scaled by the chord.
// Sampled densely and stopped where it first reaches the scalp (it may graze it early).
std::vector<Eigen::Vector3d> CurvePath(const RootOptions& o, const Ellipsoid& e, const Eigen::Vector3d& p0, const Eigen::Vector3d& u, double h) {
  const EllipsoidPoint end = NearestOnEllipsoid(e.centre_m, e.semi_axes_m, p0 + o.lead * h * u);
  const Eigen::Vector3d q = end.point, t1 = -end.normal;
  const double scale = (q - p0).norm();
  auto curve = [&](double t) {
    const double t2 = t * t, t3 = t2 * t;
    return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * scale * u + (-2 * t3 + 3 * t2) * q + (t3 - t2) * scale * t1;
  };
  const int n = 256;
  std::vector<Eigen::Vector3d> c{p0};
  for (int i = 1; i <= n; ++i) {
    const Eigen::Vector3d x = curve(double(i) / n);
    if (i == n || Level(e, x) <= 0) {
      c.push_back(i == n ? q : Crossing(e, c.back(), x));
      break;
    }
    c.push_back(x);
  }
  return c;
}

// kFlow: steps of sample_step_m from the root p0, first along u, each turning by flow_follow
// toward the flow at the path (or its own direction where no hair is near), and each bent down
// to descend at least min_descent_deg into the scalp. Ends on the scalp, or with *reached false
// after max_extension_m.
std::vector<Eigen::Vector3d> FlowPath(const RootOptions& o, const Ellipsoid& e, const Eigen::Vector3d& p0, const Eigen::Vector3d& u,
                                      const HairFlow* flow, size_t self, bool* reached) {
  // v, bent down to descend at least `deg` from the tangent plane of the outward normal n.
  auto descend = [](const Eigen::Vector3d& v, const Eigen::Vector3d& n, double deg) -> Eigen::Vector3d {
    const double s = std::sin(DegToRad(deg));
    if (-v.dot(n) >= s) return v;
    Eigen::Vector3d t = v - v.dot(n) * n;
    if (t.norm() < 1e-9) t = n.unitOrthogonal();
    return std::cos(DegToRad(deg)) * t.normalized() - s * n;
  };
  std::vector<Eigen::Vector3d> c{p0};
  Eigen::Vector3d x = p0, d = u;
  for (double length = 0; length < o.max_extension_m; length += o.sample_step_m) {
    const Eigen::Vector3d n = NearestOnEllipsoid(e.centre_m, e.semi_axes_m, x).normal;  // outward
    Eigen::Vector3d f = d;
    if (flow != nullptr) flow->Direction(x, d, self, o.flow_radius_m, size_t(o.flow_samples), &f);
    // The step itself descends at least min_descent_deg, reached over the first direction_arc_m
    // so that the path leaves the strand without a kink.
    const double least = o.min_descent_deg * std::min(1.0, (length + o.sample_step_m) / o.direction_arc_m);
    d = descend(((1 - o.flow_follow) * d + o.flow_follow * descend(f, n, o.min_descent_deg)).normalized(), n, least);
    const Eigen::Vector3d next = x + o.sample_step_m * d;
    if (Level(e, next) <= 0) {
      c.push_back(Crossing(e, x, next));
      *reached = true;
      return c;
    }
    c.push_back(next);
    x = next;
  }
  *reached = false;
  return c;
}

}  // namespace

HairFlow::HairFlow(const std::vector<Strand>& strands, double step_m) {
  for (size_t i = 0; i < strands.size(); ++i) {
    std::vector<Eigen::Vector3d> p;
    for (const auto& q : strands[i].points) {
      const Eigen::Vector3d x(q[0], q[1], q[2]);
      if (x.allFinite() && (p.empty() || (x - p.back()).norm() > 1e-9)) p.push_back(x);
    }
    if (p.size() < 2) continue;
    const std::vector<Eigen::Vector3d> r = ResampleByArcLength(p, std::max(2, int(std::ceil(PolylineLength(p) / step_m)) + 1));
    for (size_t k = 0; k < r.size(); ++k) {
      const Eigen::Vector3d t = r[std::min(k + 1, r.size() - 1)] - r[k > 0 ? k - 1 : 0];
      if (t.norm() <= 1e-12) continue;
      points_.push_back(r[k].cast<float>());
      tangents_.push_back(t.normalized().cast<float>());
      strand_.push_back(i);
    }
  }
  tree_ = std::make_unique<NearestPoints>(points_);
}

HairFlow::~HairFlow() = default;

bool HairFlow::Direction(const Eigen::Vector3d& x, const Eigen::Vector3d& along, size_t self, double radius_m, size_t samples,
                         Eigen::Vector3d* out) const {
  std::vector<uint32_t> near;
  tree_->KNearest(x.cast<float>(), samples, &near);
  const double inv_two_sigma2 = 1.0 / (2 * 0.25 * radius_m * radius_m);
  // The orientation tensor: its main axis is the mean orientation, whichever way each strand ran.
  Eigen::Matrix3d tensor = Eigen::Matrix3d::Zero();
  for (uint32_t j : near) {
    const double d2 = (points_[j].cast<double>() - x).squaredNorm();
    if (strand_[j] == self || d2 > radius_m * radius_m) continue;
    const Eigen::Vector3d t = tangents_[j].cast<double>();
    tensor += std::exp(-d2 * inv_two_sigma2) * t * t.transpose();
  }
  const double trace = tensor.trace();
  if (!(trace > 0)) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(tensor);
  // Orientations spread over more than a plane give none.
  if (eig.eigenvalues()(2) < 0.5 * trace) return false;
  const Eigen::Vector3d axis = eig.eigenvectors().col(2);
  *out = axis.dot(along) < 0 ? -axis : axis;
  return true;
}

RootOutcome AttachRoot(const RootOptions& o, const Ellipsoid& e, std::vector<Eigen::Vector3d>* points, double* extrapolated_m, const HairFlow* flow,
                       size_t self) {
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
  bool reached = true;
  std::vector<Eigen::Vector3d> c = o.path == RootPath::kFlow ? FlowPath(o, e, p[0], u, flow, self, &reached) : CurvePath(o, e, p[0], u, h);
  if (!reached) return RootOutcome::kTooFar;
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
  std::vector<std::vector<Eigen::Vector3d>> points(strands.size());
  for (size_t i = 0; i < strands.size(); ++i) {
    for (const auto& q : strands[i].points) {
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]))
        return InvalidArgument("roots: strand " + std::to_string(i) + " has a non-finite point");
      const Eigen::Vector3d x(q[0], q[1], q[2]);
      if (points[i].empty() || (x - points[i].back()).norm() > 1e-9) points[i].push_back(x);
    }
  }
  std::unique_ptr<HairFlow> flow;
  if (o.path == RootPath::kFlow) flow = std::make_unique<HairFlow>(strands, 2 * o.sample_step_m);
  // Each strand on its own (the flow is of the input strands, not of the grown ones), so the
  // result is the same on any number of threads.
  std::vector<RootOutcome> outcomes(strands.size());
  std::vector<double> extrapolated(strands.size(), 0);
  ParallelFor(strands.size(), o.threads, [&](size_t i) { outcomes[i] = AttachRoot(o, scalp, &points[i], &extrapolated[i], flow.get(), i); });
  RootResult result;
  RootSummary& sum = result.summary;
  std::vector<double> lengths;
  for (size_t i = 0; i < strands.size(); ++i) {
    ++sum.strands_in;
    std::vector<Eigen::Vector3d>& p = points[i];
    const RootOutcome out = outcomes[i];
    bool reachable = true;
    switch (out) {
      case RootOutcome::kOnScalp: ++sum.on_scalp; break;
      case RootOutcome::kExtended: ++sum.extended, lengths.push_back(extrapolated[i]); break;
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
    result.extrapolated_root_m.push_back(extrapolated[i]);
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
