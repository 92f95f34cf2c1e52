#include "common/geometry/ellipsoid.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>

namespace hair {

EllipsoidPoint NearestOnEllipsoid(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& a, const Eigen::Vector3d& query_m) {
  assert(a.minCoeff() > 0);
  const Eigen::Vector3d q = query_m - centre_m;
  // In the first octant (the nearest point keeps the query's signs). A coordinate of exactly 0 is
  // nudged off it so that the equation below keeps its pole at -min(a)^2.
  const double scale = a.maxCoeff();
  Eigen::Vector3d y;
  for (int i = 0; i < 3; ++i) y[i] = std::max(std::abs(q[i]), 1e-12 * scale);
  const Eigen::Vector3d a2 = a.cwiseProduct(a);
  // x_i = a_i^2 y_i / (t + a_i^2) with F(t) = sum (a_i y_i / (t + a_i^2))^2 - 1 = 0; F falls
  // monotonically on t > -min(a_i^2), from +inf to -1. Outside the root is t > 0, inside t < 0.
  auto f = [&](double t) {
    double s = 0;
    for (int i = 0; i < 3; ++i) {
      const double r = a[i] * y[i] / (t + a2[i]);
      s += r * r;
    }
    return s - 1;
  };
  double lo = -a2.minCoeff(), hi = a.maxCoeff() * y.norm();
  if (f(0) < 0)
    hi = 0;
  else
    lo = 0;
  for (int it = 0; it < 200 && hi - lo > 1e-30 * (1 + std::abs(lo)); ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (f(mid) > 0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  EllipsoidPoint out;
  Eigen::Vector3d x, n;
  for (int i = 0; i < 3; ++i) {
    x[i] = std::copysign(a2[i] * y[i] / (t + a2[i]), q[i]);
    n[i] = x[i] / a2[i];
  }
  // Back onto the surface exactly (the bisection's last step leaves it a rounding error off).
  const double k = 1.0 / std::sqrt((x.array() / a.array()).square().sum());
  x *= k;
  out.point = centre_m + x;
  out.normal = n.normalized();
  const double inside = (q.array() / a.array()).square().sum() - 1;
  out.signed_distance_m = (inside < 0 ? -1.0 : 1.0) * (q - x).norm();
  return out;
}

}  // namespace hair
