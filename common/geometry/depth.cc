#include "common/geometry/depth.h"

#include <cmath>

#include "common/core/status.h"
#include "common/geometry/camera.h"

namespace hair {

OrganizedPoints DepthToPoints(const Intrinsics& k, const DepthImage& depth) {
  OrganizedPoints out;
  out.width = depth.width;
  out.height = depth.height;
  out.points.assign(depth.data.size(), Eigen::Vector3f::Zero());
  out.valid.assign(depth.data.size(), 0);
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      uint16_t d = depth.at(u, v);
      if (d == 0) continue;
      size_t i = size_t(v) * depth.width + u;
      out.points[i] = Deproject(k, {double(u), double(v)}, d * depth.unit_m).cast<float>();
      out.valid[i] = 1;
    }
  }
  return out;
}

std::optional<Eigen::Vector2d> DepthPointToColorPixel(const Intrinsics& color, const RigidTransform& rgb_from_depth, const Eigen::Vector3d& p_depth) {
  return Project(color, rgb_from_depth * p_depth);  // (3.4), then (3.5)-(3.6)
}

TemporalFilterResult TemporalFilter(std::span<const DepthImage> frames) {
  TemporalFilterResult r;
  if (frames.empty()) return r;
  r.width = frames[0].width;
  r.height = frames[0].height;
  size_t n = frames[0].data.size();
  std::vector<double> sum(n, 0.0);
  r.count.assign(n, 0);
  for (const DepthImage& f : frames) {
    HAIR_CHECK(f.width == r.width && f.height == r.height);
    for (size_t i = 0; i < n; ++i) {
      if (f.data[i] == 0) continue;
      sum[i] += f.data[i] * f.unit_m;
      ++r.count[i];
    }
  }
  r.mean_m.assign(n, 0.f);
  for (size_t i = 0; i < n; ++i) {
    if (r.count[i]) r.mean_m[i] = float(sum[i] / r.count[i]);
  }
  return r;
}

DepthImage QuantizeDepth(const TemporalFilterResult& f, double unit_m) {
  DepthImage d(f.width, f.height, unit_m);
  for (size_t i = 0; i < d.data.size(); ++i) {
    double c = std::round(f.mean_m[i] / unit_m);
    d.data[i] = f.count[i] ? uint16_t(std::clamp(c, 1.0, 65535.0)) : 0;
  }
  return d;
}

}  // namespace hair
