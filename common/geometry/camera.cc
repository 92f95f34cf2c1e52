#include "common/geometry/camera.h"

namespace hair {

Eigen::Vector2d Distort(const Intrinsics& k, const Eigen::Vector2d& n) {
  const auto& d = k.distortion;
  double x = n.x(), y = n.y();
  double r2 = x * x + y * y;
  double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {xd, yd};
}

Eigen::Vector2d Undistort(const Intrinsics& k, const Eigen::Vector2d& dn, int iterations) {
  if (!k.HasDistortion()) return dn;
  Eigen::Vector2d n = dn;
  for (int i = 0; i < iterations; ++i) {
    Eigen::Vector2d err = Distort(k, n) - dn;
    n -= err;
    if (err.squaredNorm() < 1e-24) break;
  }
  return n;
}

std::optional<Eigen::Vector2d> Project(const Intrinsics& k, const Eigen::Vector3d& p) {
  if (p.z() <= 0) return std::nullopt;
  Eigen::Vector2d n(p.x() / p.z(), p.y() / p.z());
  if (k.HasDistortion()) n = Distort(k, n);
  return Eigen::Vector2d(k.fx * n.x() + k.cx, k.fy * n.y() + k.cy);
}

Eigen::Vector3d Deproject(const Intrinsics& k, const Eigen::Vector2d& px, double z_m) {
  // (3.1)-(3.3): the thesis writes the inverse focal length as f and flips y for a y-up frame;
  // we keep OpenCV's y-down camera frame and put any flip into rig_from_station.
  Eigen::Vector2d n((px.x() - k.cx) / k.fx, (px.y() - k.cy) / k.fy);
  if (k.HasDistortion()) n = Undistort(k, n);
  return {n.x() * z_m, n.y() * z_m, z_m};
}

Eigen::Vector3d PixelRay(const Intrinsics& k, const Eigen::Vector2d& px) { return Deproject(k, px, 1.0).normalized(); }

}  // namespace hair
