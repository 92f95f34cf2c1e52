#include "server/calib/board_depth.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "common/geometry/camera.h"

namespace hair::calib {
bool FitPlane(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* centre, Eigen::Vector3d* normal) {
  if (pts.size() < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p;
  c /= double(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU);
  if (svd.singularValues()(1) < 1e-12) return false;  // on a line
  *centre = c;
  *normal = svd.matrixU().col(2);
  return true;
}

std::vector<std::optional<Eigen::Vector3d>> LiftCorners(const DepthPatch& depth, const Intrinsics& k, const std::vector<Eigen::Vector2d>& ir_corners,
                                                        const Eigen::Vector2d& offset, int radius_px) {
  std::vector<std::optional<Eigen::Vector3d>> out(ir_corners.size());
  for (size_t i = 0; i < ir_corners.size(); ++i) {
    const Eigen::Vector2d px = ir_corners[i] - offset;
    std::vector<Eigen::Vector3d> near;
    const int u0 = int(std::lround(px.x())), v0 = int(std::lround(px.y()));
    for (int v = v0 - radius_px; v <= v0 + radius_px; ++v)
      for (int u = u0 - radius_px; u <= u0 + radius_px; ++u)
        if (double z = depth.At(u, v); z > 0) near.push_back(Deproject(k, Eigen::Vector2d(u, v), z));
    // At least half the window: a corner in a hole or at the edge of the readings is left out.
    if (near.size() < size_t((2 * radius_px + 1) * (2 * radius_px + 1) / 2)) continue;
    Eigen::Vector3d c, n;
    if (!FitPlane(near, &c, &n)) continue;
    const double d = n.dot(c);
    const Eigen::Vector3d ray = PixelRay(k, px);
    const double along = n.dot(ray);
    if (std::abs(along) < 1e-3) continue;  // the plane is edge-on to the ray
    out[i] = ray * (d / along);
  }
  return out;
}

std::vector<Eigen::Vector3d> BoardSurfaceReadings(const DepthPatch& depth, const std::vector<Eigen::Vector2d>& ir_corners, int cols,
                                                  const Eigen::Vector2d& offset, int step_px, double inset) {
  std::vector<Eigen::Vector3d> out;
  if (cols < 2 || ir_corners.size() < size_t(2 * cols) || ir_corners.size() % size_t(cols) != 0) return out;
  const size_t rows = ir_corners.size() / size_t(cols);
  // The outer corners' quadrilateral in depth pixels, shrunk towards its centre.
  Eigen::Vector2d q[4] = {ir_corners[0], ir_corners[size_t(cols) - 1], ir_corners.back(), ir_corners[(rows - 1) * size_t(cols)]};
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (auto& p : q) centre += (p - offset) / 4;
  for (auto& p : q) p = centre + (1 - inset) * (p - offset - centre);
  auto inside = [&](const Eigen::Vector2d& p) {
    int sign = 0;
    for (int e = 0; e < 4; ++e) {
      const Eigen::Vector2d a = q[e], b = q[(e + 1) % 4];
      const double cross = (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
      const int s = cross > 0 ? 1 : -1;
      if (sign == 0)
        sign = s;
      else if (s != sign)
        return false;
    }
    return true;
  };
  double x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  for (const auto& p : q) {
    x_lo = std::min(x_lo, p.x()), x_hi = std::max(x_hi, p.x());
    y_lo = std::min(y_lo, p.y()), y_hi = std::max(y_hi, p.y());
  }
  for (int v = int(std::ceil(y_lo)); v <= int(y_hi); v += step_px)
    for (int u = int(std::ceil(x_lo)); u <= int(x_hi); u += step_px)
      if (inside(Eigen::Vector2d(u, v)))
        if (double z = depth.At(u, v); z > 0) out.emplace_back(u, v, z);
  return out;
}

}  // namespace hair::calib
