#include "server/hair/spline.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/core/units.h"

namespace hair::strands {

constexpr size_t kArcPerSegment = 16;  // arc-length table samples per knot interval

std::vector<Eigen::Vector3d> ToPoints(const Strand& strand) {
  std::vector<Eigen::Vector3d> p;
  p.reserve(strand.points.size());
  for (const auto& q : strand.points) p.emplace_back(q[0], q[1], q[2]);
  return p;
}

Strand ToStrand(const std::vector<Eigen::Vector3d>& points) {
  Strand s;
  s.points.reserve(points.size());
  for (const auto& p : points) s.points.push_back({float(p.x()), float(p.y()), float(p.z())});
  return s;
}

double PolylineLength(const std::vector<Eigen::Vector3d>& points) {
  double len = 0;
  for (size_t i = 1; i < points.size(); ++i) len += (points[i] - points[i - 1]).norm();
  return len;
}

Result<StrandSpline> StrandSpline::Fit(const Strand& strand, double alpha, double min_spacing_m) {
  return Fit(ToPoints(strand), alpha, min_spacing_m);
}

Result<StrandSpline> StrandSpline::Fit(const std::vector<Eigen::Vector3d>& input, double alpha, double min_spacing_m) {
  if (!(alpha >= 0 && alpha <= 1)) return InvalidArgument("spline: alpha must be in [0, 1] (0.5 is centripetal)");
  if (!(min_spacing_m >= 0)) return InvalidArgument("spline: min_spacing_m must be >= 0");
  StrandSpline s;
  for (size_t i = 0; i < input.size(); ++i) {
    if (!input[i].allFinite()) return InvalidArgument("spline: point " + std::to_string(i) + " is not finite");
    if (s.points_.empty() || (input[i] - s.points_.back()).norm() > min_spacing_m) s.points_.push_back(input[i]);
  }
  if (s.points_.size() < 2)
    return InvalidArgument("spline: needs at least 2 distinct points, got " + std::to_string(s.points_.size()) + " of " +
                           std::to_string(input.size()));
  const size_t n = s.points_.size() - 1;  // intervals
  s.knots_.resize(n + 1, 0.0);
  std::vector<double> h(n);
  for (size_t j = 0; j < n; ++j) {
    // Lee's centripetal step; alpha = 0 would give equal steps, which stay > 0.
    h[j] = std::pow((s.points_[j + 1] - s.points_[j]).norm(), alpha);
    s.knots_[j + 1] = s.knots_[j] + h[j];
  }
  // Second derivatives M at the knots; M0 = M1 and Mn = M(n-1) (parabolic runout).
  std::vector<Eigen::Vector3d> m(n + 1, Eigen::Vector3d::Zero());
  if (n >= 2) {
    const size_t k = n - 1;  // unknowns M1..M(n-1)
    std::vector<double> lower(k), diag(k), upper(k);
    std::vector<Eigen::Vector3d> rhs(k);
    for (size_t r = 0; r < k; ++r) {
      const size_t j = r + 1;
      lower[r] = h[j - 1];
      upper[r] = h[j];
      diag[r] = 2 * (h[j - 1] + h[j]);
      rhs[r] = 6 * ((s.points_[j + 1] - s.points_[j]) / h[j] - (s.points_[j] - s.points_[j - 1]) / h[j - 1]);
    }
    diag[0] += h[0];
    diag[k - 1] += h[n - 1];
    // Thomas algorithm: the system is strictly diagonally dominant, so no pivoting is needed.
    for (size_t r = 1; r < k; ++r) {
      const double w = lower[r] / diag[r - 1];
      diag[r] -= w * upper[r - 1];
      rhs[r] -= w * rhs[r - 1];
    }
    m[k] = rhs[k - 1] / diag[k - 1];
    for (size_t r = k - 1; r-- > 0;) m[r + 1] = (rhs[r] - upper[r] * m[r + 2]) / diag[r];
    m[0] = m[1];
    m[n] = m[n - 1];
  }
  s.b_.resize(n);
  s.c_.resize(n);
  s.d_.resize(n);
  for (size_t j = 0; j < n; ++j) {
    s.b_[j] = (s.points_[j + 1] - s.points_[j]) / h[j] - h[j] * (2 * m[j] + m[j + 1]) / 6;
    s.c_[j] = m[j] / 2;
    s.d_[j] = (m[j + 1] - m[j]) / (6 * h[j]);
  }
  return s;
}

size_t StrandSpline::Segment(double t) const {
  auto it = std::upper_bound(knots_.begin(), knots_.end(), t);
  size_t j = it == knots_.begin() ? 0 : size_t(it - knots_.begin()) - 1;
  return std::min(j, b_.size() - 1);
}

Eigen::Vector3d StrandSpline::Evaluate(double t) const {
  const size_t j = Segment(t);
  const double u = t - knots_[j];
  return points_[j] + u * (b_[j] + u * (c_[j] + u * d_[j]));
}

Eigen::Vector3d StrandSpline::Derivative(double t, int order) const {
  if (order <= 0) return Evaluate(t);
  const size_t j = Segment(t);
  const double u = t - knots_[j];
  switch (order) {
    case 1: return b_[j] + u * (2 * c_[j] + 3 * u * d_[j]);
    case 2: return 2 * c_[j] + 6 * u * d_[j];
    case 3: return 6 * d_[j];
    default: return Eigen::Vector3d::Zero();
  }
}

double StrandSpline::Curvature(double t) const {
  const Eigen::Vector3d d1 = Derivative(t, 1), d2 = Derivative(t, 2);
  const double speed = d1.norm();
  if (speed <= 0) return 0;
  return d1.cross(d2).norm() / (speed * speed * speed);  // (4.7)
}

double StrandSpline::PlaneCurvature(double t) const {
  const Eigen::Vector3d d1 = Derivative(t, 1), d2 = Derivative(t, 2);
  const double speed2 = d1.x() * d1.x() + d1.y() * d1.y();
  if (speed2 <= 0) return 0;
  return std::abs(d1.x() * d2.y() - d2.x() * d1.y()) / std::pow(speed2, 1.5);  // (4.6)
}

double StrandSpline::Torsion(double t) const {
  const Eigen::Vector3d d1 = Derivative(t, 1), d2 = Derivative(t, 2), d3 = Derivative(t, 3);
  const Eigen::Vector3d cross = d1.cross(d2);
  const double cross2 = cross.squaredNorm();
  const double speed = d1.norm();
  if (cross2 <= 1e-24 * std::pow(speed, 6)) return 0;
  return d3.dot(cross) / cross2;  // (4.8)
}

double StrandSpline::Slope(double t) const {
  const Eigen::Vector3d d1 = Derivative(t, 1);
  if (d1.x() == 0) return d1.y() >= 0 ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
  return d1.y() / d1.x();  // (4.9)
}

namespace {

double SlopeAngleOf(double dx, double dy) {
  double a = RadToDeg(std::atan2(dy, dx));
  if (a <= -90) a += 180;
  if (a > 90) a -= 180;
  return a;
}

}  // namespace

double StrandSpline::SlopeAngleDeg(double t) const {
  const Eigen::Vector3d d1 = Derivative(t, 1);
  return SlopeAngleOf(d1.x(), d1.y());
}

std::vector<Eigen::Vector3d> StrandSpline::Sample(int per_segment) const {
  per_segment = std::max(per_segment, 1);
  std::vector<Eigen::Vector3d> out;
  out.reserve(b_.size() * per_segment + 1);
  for (size_t j = 0; j < b_.size(); ++j)
    for (int k = 0; k < per_segment; ++k) out.push_back(Evaluate(knots_[j] + (knots_[j + 1] - knots_[j]) * k / per_segment));
  out.push_back(points_.back());
  return out;
}

void StrandSpline::BuildArcTable() const {
  if (!arc_t_.empty()) return;
  constexpr size_t kPerSegment = kArcPerSegment;
  arc_t_.reserve(b_.size() * kPerSegment + 1);
  arc_s_.reserve(b_.size() * kPerSegment + 1);
  Eigen::Vector3d prev = points_.front();
  double s = 0;
  for (size_t j = 0; j < b_.size(); ++j)
    for (size_t k = 0; k < kPerSegment; ++k) {
      const double t = knots_[j] + (knots_[j + 1] - knots_[j]) * double(k) / kPerSegment;
      const Eigen::Vector3d p = Evaluate(t);
      s += (p - prev).norm();
      prev = p;
      arc_t_.push_back(t);
      arc_s_.push_back(s);
    }
  s += (points_.back() - prev).norm();
  arc_t_.push_back(knots_.back());
  arc_s_.push_back(s);
}

double StrandSpline::Length() const {
  BuildArcTable();
  return arc_s_.back();
}

double StrandSpline::ArcLengthAtKnot(size_t j) const {
  BuildArcTable();
  return arc_s_[std::min(j * kArcPerSegment, arc_s_.size() - 1)];
}

double StrandSpline::ParameterAtArcLength(double s_m) const {
  BuildArcTable();
  if (s_m <= 0) return arc_t_.front();
  if (s_m >= arc_s_.back()) return arc_t_.back();
  const size_t i = size_t(std::lower_bound(arc_s_.begin(), arc_s_.end(), s_m) - arc_s_.begin());
  if (i == 0) return arc_t_.front();
  const double ds = arc_s_[i] - arc_s_[i - 1];
  const double f = ds > 0 ? (s_m - arc_s_[i - 1]) / ds : 0;
  return arc_t_[i - 1] + f * (arc_t_[i] - arc_t_[i - 1]);
}

std::vector<Eigen::Vector3d> StrandSpline::SampleByArcLength(int count) const {
  count = std::max(count, 2);
  const double len = Length();
  std::vector<Eigen::Vector3d> out;
  out.reserve(count);
  out.push_back(points_.front());
  for (int i = 1; i + 1 < count; ++i) out.push_back(Evaluate(ParameterAtArcLength(len * i / (count - 1))));
  out.push_back(points_.back());
  return out;
}

namespace {

EndShape MeasureEnd(const StrandSpline& s, double t_end, double t_window) {
  EndShape e;
  e.point = s.Evaluate(t_end);
  Eigen::Vector3d chord = e.point - s.Evaluate(t_window);
  if (chord.norm() <= 0) chord = (t_end >= t_window ? 1.0 : -1.0) * s.Derivative(t_end, 1);
  if (chord.norm() > 0) e.outward = chord.normalized();
  constexpr int kSamples = 8;
  for (int k = 0; k <= kSamples; ++k) {
    const double t = t_window + (t_end - t_window) * k / kSamples;
    e.curvature_per_m += s.Curvature(t) / (kSamples + 1);
    e.plane_curvature_per_m += s.PlaneCurvature(t) / (kSamples + 1);
    e.torsion_per_m += s.Torsion(t) / (kSamples + 1);
  }
  if (e.outward.x() == 0)
    e.slope = e.outward.y() >= 0 ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
  else
    e.slope = e.outward.y() / e.outward.x();
  e.slope_angle_deg = SlopeAngleOf(e.outward.x(), e.outward.y());
  return e;
}

}  // namespace

StrandShape DescribeStrand(const StrandSpline& s, double end_window_m) {
  StrandShape shape;
  shape.length_m = s.Length();
  shape.straight_distance_m = (s.points().back() - s.points().front()).norm();  // (4.11)
  constexpr int kPerSegment = 8;
  size_t count = 0;
  for (size_t j = 0; j + 1 < s.knots().size(); ++j)
    for (int k = 0; k < kPerSegment; ++k) {
      const double t = s.knots()[j] + (s.knots()[j + 1] - s.knots()[j]) * k / kPerSegment;
      const double kappa = s.Curvature(t);
      shape.mean_curvature_per_m += kappa;
      shape.max_curvature_per_m = std::max(shape.max_curvature_per_m, kappa);
      shape.mean_abs_torsion_per_m += std::abs(s.Torsion(t));
      ++count;
    }
  if (count > 0) {
    shape.mean_curvature_per_m /= double(count);
    shape.mean_abs_torsion_per_m /= double(count);
  }
  const double w = std::clamp(end_window_m, 0.0, shape.length_m);
  shape.root = MeasureEnd(s, s.t_begin(), s.ParameterAtArcLength(w));
  shape.tip = MeasureEnd(s, s.t_end(), s.ParameterAtArcLength(shape.length_m - w));
  return shape;
}

}  // namespace hair::strands
