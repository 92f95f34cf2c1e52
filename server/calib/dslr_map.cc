#include "server/calib/dslr_map.h"

#include <Eigen/Dense>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "common/geometry/camera.h"

namespace hair::calib {

Result<PiecewiseLinearMap> PiecewiseLinearMap::Build(const std::vector<Eigen::Vector2d>& rgb, const std::vector<Eigen::Vector2d>& dslr) {
  if (rgb.size() != dslr.size())
    return InvalidArgument("point lists differ in length: " + std::to_string(rgb.size()) + " RGB, " + std::to_string(dslr.size()) + " DSLR");
  if (rgb.size() < 3) return InvalidArgument("a piecewise-linear map needs at least 3 matching points, got " + std::to_string(rgb.size()));
  double x_lo = 1e18, y_lo = 1e18, x_hi = -1e18, y_hi = -1e18;
  for (const auto& p : rgb) x_lo = std::min(x_lo, p.x()), y_lo = std::min(y_lo, p.y()), x_hi = std::max(x_hi, p.x()), y_hi = std::max(y_hi, p.y());
  cv::Subdiv2D subdiv(cv::Rect(int(x_lo) - 2, int(y_lo) - 2, int(x_hi - x_lo) + 5, int(y_hi - y_lo) + 5));
  std::vector<int> vertex_of;  // Subdiv2D vertex id -> point index
  for (size_t i = 0; i < rgb.size(); ++i) {
    const int id = subdiv.insert(cv::Point2f(float(rgb[i].x()), float(rgb[i].y())));
    if (id >= int(vertex_of.size())) vertex_of.resize(size_t(id) + 1, -1);
    vertex_of[size_t(id)] = int(i);
  }
  std::vector<cv::Vec6f> tris;
  subdiv.getTriangleList(tris);
  PiecewiseLinearMap m;
  for (const auto& t : tris) {
    int idx[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      // Triangles touching Subdiv2D's outer frame have a vertex that is none of ours.
      const cv::Point2f p(t[2 * k], t[2 * k + 1]);
      int best = -1;
      for (size_t i = 0; i < rgb.size(); ++i)
        if (std::abs(rgb[i].x() - p.x) < 1e-3 && std::abs(rgb[i].y() - p.y) < 1e-3) best = int(i);
      if (best < 0) ok = false;
      idx[k] = best;
    }
    if (!ok) continue;
    Eigen::Matrix3d src;
    Eigen::Matrix<double, 2, 3> dst;
    for (int k = 0; k < 3; ++k) {
      src.col(k) = Eigen::Vector3d(rgb[size_t(idx[k])].x(), rgb[size_t(idx[k])].y(), 1);
      dst.col(k) = dslr[size_t(idx[k])];
    }
    if (std::abs(src.determinant()) < 1e-6) continue;  // a sliver
    Triangle tri;
    tri.a = rgb[size_t(idx[0])], tri.b = rgb[size_t(idx[1])], tri.c = rgb[size_t(idx[2])];
    tri.affine = dst * src.inverse();
    m.affine_.push_back(tri);
  }
  if (m.affine_.empty()) return InvalidArgument("the points are collinear: no triangle to map through");
  return m;
}

Eigen::Vector2d PiecewiseLinearMap::Map(const Eigen::Vector2d& p) const {
  // The triangle holding the pixel, else the one whose nearest barycentric coordinate is least
  // negative: outside the board the nearest triangle's map extrapolates.
  const Triangle* best = nullptr;
  double best_min = -std::numeric_limits<double>::infinity();
  for (const auto& t : affine_) {
    Eigen::Matrix2d e;
    e.col(0) = t.b - t.a, e.col(1) = t.c - t.a;
    const Eigen::Vector2d l = e.inverse() * (p - t.a);
    const double w = std::min({1 - l.x() - l.y(), l.x(), l.y()});
    if (w > best_min) best_min = w, best = &t;
    if (w >= 0) break;
  }
  return best->affine * Eigen::Vector3d(p.x(), p.y(), 1);
}

std::optional<Eigen::Vector2d> ProjectToDslr(const StationCalibration& s, const Eigen::Vector3d& p_depth) {
  return Project(s.dslr, s.dslr_from_rgb * (s.rgb_from_depth * p_depth));
}

}  // namespace hair::calib
