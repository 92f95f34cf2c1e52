#include "server/eval/skull_error.h"

namespace hair::eval {

SkullError CompareSkullSphere(const Eigen::Vector3d& centre_m, double radius_m, const TruthHead& truth) {
  SkullError e;
  e.centre_offset_m = centre_m - truth.centre_m;
  e.centre_error_m = e.centre_offset_m.norm();
  e.radius_error_m = radius_m - truth.radius_m();
  e.axes_error_m = Eigen::Vector3d::Constant(radius_m) - truth.semi_axes_m;
  return e;
}

SkullError CompareSkullEllipsoid(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& semi_axes_m, const TruthHead& truth) {
  SkullError e;
  e.centre_offset_m = centre_m - truth.centre_m;
  e.centre_error_m = e.centre_offset_m.norm();
  e.radius_error_m = semi_axes_m.mean() - truth.radius_m();
  e.axes_error_m = semi_axes_m - truth.semi_axes_m;
  return e;
}

}  // namespace hair::eval
