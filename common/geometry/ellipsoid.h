// The nearest point of an axis-aligned ellipsoid to a point, with its outward normal and the signed
// distance: the scalp a strand's root attaches to (server/hair/roots.h) and is scored against.
#pragma once

#include <Eigen/Core>

namespace hair {

struct EllipsoidPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // on the surface
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  // outward unit normal there
  double signed_distance_m = 0;                       // from the query to `point`: > 0 outside, < 0 inside
};

// semi_axes_m along X, Y, Z, each > 0 (a bug otherwise). Exact to ~1e-12 m: the nearest point
// from the root of the one-variable equation of the Lagrange condition, by bisection.
EllipsoidPoint NearestOnEllipsoid(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& semi_axes_m, const Eigen::Vector3d& query_m);

}  // namespace hair
