// A centripetal parametric cubic spline through a strand's points and the shape measures the
// connection analysis reads from it: curvature, torsion and slope (thesis §4.3.2-4.3.3.1,
// (4.6)-(4.9), Lee's centripetal parametrisation [80]).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::strands {

std::vector<Eigen::Vector3d> ToPoints(const Strand& strand);
Strand ToStrand(const std::vector<Eigen::Vector3d>& points);
// Length of the polyline, metres.
double PolylineLength(const std::vector<Eigen::Vector3d>& points);

// An interpolating cubic spline, one cubic per pair of consecutive points, C2 at every inner
// point. Knots are Lee's centripetal ones, t(j+1) - t(j) = |P(j+1) - P(j)|^alpha (alpha = 0.5), so
// the parameter of a strand in metres has units of sqrt(m). End conditions are parabolic runout
// (the second derivative at an end equals its neighbour's) rather than natural: a natural spline's
// curvature is forced to zero at both ends, which is exactly where (4.12) reads it. Outside
// [t_begin, t_end] the end cubics continue (with runout ends they are parabolas), which is how
// the thesis's f(n + 1) and g(-1) of (4.14), (4.16) are evaluated.
class StrandSpline {
 public:
  // Consecutive points closer than min_spacing_m are merged first (coincident points would give
  // zero knot steps). Error: fewer than two distinct points, a non-finite coordinate, or alpha
  // outside [0, 1].
  static Result<StrandSpline> Fit(const std::vector<Eigen::Vector3d>& points, double alpha = 0.5, double min_spacing_m = 1e-7);
  static Result<StrandSpline> Fit(const Strand& strand, double alpha = 0.5, double min_spacing_m = 1e-7);

  // The points it passes through (after merging coincident ones) and their knots.
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  const std::vector<double>& knots() const { return knots_; }
  size_t size() const { return points_.size(); }
  double t_begin() const { return knots_.front(); }
  double t_end() const { return knots_.back(); }
  // The last knot step at either end: the thesis's "one step" of f(n + 1) and g(-1).
  double first_step() const { return knots_[1] - knots_[0]; }
  double last_step() const { return knots_.back() - knots_[knots_.size() - 2]; }

  Eigen::Vector3d Evaluate(double t) const;
  // d^order r / dt^order, order 1..3 (0 is Evaluate); 0 for order > 3.
  Eigen::Vector3d Derivative(double t, int order) const;

  // (4.7) |r' x r''| / |r'|^3, 1/m; 0 where the speed vanishes.
  double Curvature(double t) const;
  // (4.6) the curvature of the projection on the X-Y plane (the thesis's zero-depth plane), 1/m.
  double PlaneCurvature(double t) const;
  // (4.8) (r' x r'') . r''' / |r' x r''|^2, 1/m; 0 where the curve is locally straight (no
  // osculating plane: |r' x r''| below 1e-12 of |r'|^3).
  double Torsion(double t) const;
  // (4.9) dy/dx of the X-Y projection; +-infinity where dx/dt = 0 (a vertical tangent), never NaN.
  double Slope(double t) const;
  // The slope as the angle of the tangent line in the X-Y plane, degrees in (-90, 90]: the form of
  // (4.9) that stays finite for hanging hair.
  double SlopeAngleDeg(double t) const;

  // Points at `per_segment` even parameter steps in every knot interval, both ends included.
  std::vector<Eigen::Vector3d> Sample(int per_segment) const;
  // The parameter at arc length s from the start (clamped to [0, length]), from a table of
  // `per_segment` samples per interval built on first use.
  double ParameterAtArcLength(double s_m) const;
  double Length() const;
  // Arc length from the start to knot j, metres.
  double ArcLengthAtKnot(size_t j) const;
  // `count` (>= 2) points evenly spaced by arc length along the spline, root and tip included.
  std::vector<Eigen::Vector3d> SampleByArcLength(int count) const;

 private:
  StrandSpline() = default;
  size_t Segment(double t) const;
  void BuildArcTable() const;
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> knots_;
  // Per interval j: r(t) = a + b u + c u^2 + d u^3, u = t - knots_[j].
  std::vector<Eigen::Vector3d> b_, c_, d_;
  mutable std::vector<double> arc_t_, arc_s_;
};

// Shape measures at one end of a strand, over its last end_window_m of arc length.
struct EndShape {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  // Unit direction leaving the strand at this end (root: away from the tip; tip: away from the
  // root), the chord over the window, which 1 mm of noise on the points moves far less than r'.
  Eigen::Vector3d outward = Eigen::Vector3d::UnitY();
  double curvature_per_m = 0;        // (4.7), mean over the window
  double plane_curvature_per_m = 0;  // (4.6), mean over the window
  double torsion_per_m = 0;          // (4.8), mean over the window
  double slope = 0;                  // (4.9) of the outward chord in the X-Y plane, +-inf if vertical
  double slope_angle_deg = 0;        // the same as an angle in (-90, 90]
};

// A strand's descriptors (thesis §4.3.2: "slope, curvature, and straight distance").
struct StrandShape {
  double length_m = 0;
  double straight_distance_m = 0;  // (4.11) root to tip
  double mean_curvature_per_m = 0;
  double max_curvature_per_m = 0;
  double mean_abs_torsion_per_m = 0;
  EndShape root, tip;
};

// Sampled at 8 points per knot interval. end_window_m > 0 (clamped to the strand's length).
StrandShape DescribeStrand(const StrandSpline& spline, double end_window_m);

}  // namespace hair::strands
