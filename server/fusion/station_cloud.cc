#include "server/fusion/station_cloud.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/geometry/camera.h"

namespace hair::fusion {
namespace {

double EdgeJump(const FlyingPixelOptions& o, double z) { return o.jump_per_m2 * z * z + o.jump_min_m; }

}  // namespace

Status FlyingPixelOptions::Validate() const {
  if (!(jump_per_m2 >= 0) || !(jump_min_m > 0)) return InvalidArgument("flying pixels: jump_per_m2 must be >= 0 and jump_min_m > 0");
  if (min_support < 0 || min_support > 8) return InvalidArgument("flying pixels: min_support must be 0..8, got " + std::to_string(min_support));
  return Status::Ok();
}

Status OutlierOptions::Validate() const {
  if (neighbours < 0) return InvalidArgument("outlier removal: neighbours must be >= 0");
  if (!(std_ratio > 0)) return InvalidArgument("outlier removal: std_ratio must be > 0");
  return Status::Ok();
}

Status DslrTextureOptions::Validate() const {
  if (zbuffer_factor < 1 || zbuffer_factor > 64) return InvalidArgument("DSLR texture: zbuffer_factor must be 1..64");
  if (!(occlusion_m > 0)) return InvalidArgument("DSLR texture: occlusion_m must be > 0");
  return Status::Ok();
}

size_t RemoveFlyingPixels(const FlyingPixelOptions& o, OrganizedPoints& pts) {
  const int w = pts.width, h = pts.height;
  std::vector<float> z(pts.points.size(), 0.f);
  for (size_t i = 0; i < z.size(); ++i)
    if (pts.valid[i]) z[i] = pts.points[i].z();
  auto depth = [&](int u, int v) -> float { return (u < 0 || v < 0 || u >= w || v >= h) ? 0.f : z[size_t(v) * w + u]; };
  // Opposite neighbours: left/right, up/down and the two diagonals.
  static constexpr int kPairs[4][4] = {{-1, 0, 1, 0}, {0, -1, 0, 1}, {-1, -1, 1, 1}, {-1, 1, 1, -1}};
  std::vector<size_t> drop;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float zc = z[size_t(v) * w + u];
      if (zc <= 0) continue;
      const double t = EdgeJump(o, zc);
      int support = 0;
      bool between = false;
      for (const auto& p : kPairs) {
        const float a = depth(u + p[0], v + p[1]), b = depth(u + p[2], v + p[3]);
        support += (a > 0 && std::abs(a - zc) <= t) + (b > 0 && std::abs(b - zc) <= t);
        if (a > 0 && b > 0 && ((a < zc - t && b > zc + t) || (b < zc - t && a > zc + t))) between = true;
      }
      if (between || support < o.min_support) drop.push_back(size_t(v) * w + u);
    }
  }
  for (size_t i : drop) pts.valid[i] = 0;
  return drop.size();
}

std::vector<Eigen::Vector3f> OrganizedNormals(const OrganizedPoints& pts, const int r, const FlyingPixelOptions& edges,
                                              std::vector<float>* roughness) {
  const int w = pts.width, h = pts.height;
  std::vector<Eigen::Vector3f> normals(pts.points.size(), Eigen::Vector3f::Zero());
  if (roughness) roughness->assign(pts.points.size(), 0.f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t c = size_t(v) * w + u;
      if (!pts.valid[c]) continue;
      const Eigen::Vector3d pc = pts.points[c].cast<double>();
      const double t = EdgeJump(edges, pc.z());
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
      int n = 0;
      for (int dv = -r; dv <= r; ++dv) {
        const int vv = v + dv;
        if (vv < 0 || vv >= h) continue;
        for (int du = -r; du <= r; ++du) {
          const int uu = u + du;
          if (uu < 0 || uu >= w) continue;
          const size_t i = size_t(vv) * w + uu;
          if (!pts.valid[i]) continue;
          const Eigen::Vector3d d = pts.points[i].cast<double>() - pc;  // centred on the pixel, for precision
          if (std::abs(d.z()) > t) continue;
          sum += d;
          sq.noalias() += d * d.transpose();
          ++n;
        }
      }
      if (n < 5) continue;
      const Eigen::Vector3d mean = sum / n;
      const Eigen::Matrix3d cov = sq / n - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(cov);
      Eigen::Vector3d nrm = es.eigenvectors().col(0);
      if (nrm.dot(pc) > 0) nrm = -nrm;  // towards the camera at the origin
      normals[c] = nrm.cast<float>();
      if (roughness) (*roughness)[c] = float(std::sqrt(std::max(0.0, es.eigenvalues()(0))));
    }
  }
  return normals;
}

std::vector<int> StatisticalInliers(const std::vector<Eigen::Vector3f>& points, const OutlierOptions& o) {
  std::vector<int> keep;
  if (o.neighbours == 0 || points.size() <= size_t(o.neighbours)) {
    keep.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) keep[i] = int(i);
    return keep;
  }
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) (*cloud)[i].getVector3fMap() = points[i];
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(cloud);
  sor.setMeanK(o.neighbours);
  sor.setStddevMulThresh(o.std_ratio);
  pcl::Indices kept;
  sor.filter(kept);
  keep.assign(kept.begin(), kept.end());
  std::sort(keep.begin(), keep.end());
  return keep;
}

StationCloud CollectStationCloud(int station_id, const OrganizedPoints& pts, const std::vector<Eigen::Vector3f>& normals,
                                 const std::vector<float>& roughness, const StationCalibration& cal, const ColorImage& rgb) {
  StationCloud out;
  out.station_id = station_id;
  out.width = pts.width, out.height = pts.height;
  const bool colour = rgb.width > 0 && rgb.height > 0 && rgb.rgb.size() == size_t(rgb.width) * rgb.height * 3;
  for (size_t i = 0; i < pts.points.size(); ++i) {
    if (!pts.valid[i] || normals[i].squaredNorm() == 0) continue;
    out.cloud.points.push_back(pts.points[i]);
    out.cloud.normals.push_back(normals[i]);
    out.pixel.push_back(int32_t(i));
    out.roughness.push_back(roughness.empty() ? 0.f : roughness[i]);
    std::array<uint8_t, 3> c{0, 0, 0};
    if (colour) {
      auto px = DepthPointToColorPixel(cal.rgb, cal.rgb_from_depth, pts.points[i].cast<double>());
      if (px) {
        const int x = int(std::lround(px->x())), y = int(std::lround(px->y()));
        if (x >= 0 && y >= 0 && x < rgb.width && y < rgb.height) {
          const uint8_t* s = &rgb.rgb[(size_t(y) * rgb.width + x) * 3];
          c = {s[0], s[1], s[2]};
        }
      }
    }
    out.cloud.colors.push_back(c);
  }
  return out;
}

void KeepPoints(StationCloud& c, const std::vector<int>& keep) {
  auto pick = [&](auto& v) {
    if (v.empty()) return;
    std::remove_reference_t<decltype(v)> out;
    out.reserve(keep.size());
    for (int i : keep) out.push_back(v[size_t(i)]);
    v.swap(out);
  };
  pick(c.cloud.points);
  pick(c.cloud.colors);
  pick(c.cloud.normals);
  pick(c.pixel);
  pick(c.roughness);
  pick(c.dslr_colors);
  pick(c.dslr_seen);
}

namespace {

Result<DslrTextureSummary> SampleDslrTexture(const DslrTextureOptions& o, const StationCalibration& cal, const DslrRegionReader& dslr,
                                             StationCloud& c) {
  DslrTextureSummary s;
  const size_t n = c.cloud.size();
  c.dslr_colors = c.cloud.colors;
  c.dslr_seen.assign(n, 0);
  if (!dslr || n == 0) {
    s.outside = n;
    return s;
  }
  const Intrinsics& k = cal.dslr;
  if (k.width <= 0 || k.height <= 0) return FailedPrecondition("station " + std::to_string(c.station_id) + ": the rig file has no DSLR intrinsics");
  const RigidTransform dslr_from_depth = cal.dslr_from_rgb * cal.rgb_from_depth;
  std::vector<Eigen::Vector2f> px(n);
  std::vector<float> zd(n, -1.f);
  const int f = o.zbuffer_factor;
  const int gw = (k.width + f - 1) / f, gh = (k.height + f - 1) / f;
  std::vector<float> zbuf(size_t(gw) * gh, std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = dslr_from_depth * c.cloud.points[i].cast<double>();
    auto q = Project(k, p);
    if (!q || q->x() < 0 || q->y() < 0 || q->x() > k.width - 1 || q->y() > k.height - 1) continue;
    px[i] = q->cast<float>();
    zd[i] = float(p.z());
    float& cell = zbuf[size_t(int(q->y()) / f) * gw + size_t(int(q->x()) / f)];
    cell = std::min(cell, zd[i]);
  }
  int x0 = k.width, y0 = k.height, x1 = -1, y1 = -1;
  for (size_t i = 0; i < n; ++i) {
    if (zd[i] < 0) {
      ++s.outside;
      continue;
    }
    if (zd[i] > zbuf[size_t(int(px[i].y()) / f) * gw + size_t(int(px[i].x()) / f)] + o.occlusion_m) {
      zd[i] = -1;
      ++s.hidden;
      continue;
    }
    x0 = std::min(x0, int(px[i].x())), y0 = std::min(y0, int(px[i].y()));
    x1 = std::max(x1, int(px[i].x()) + 1), y1 = std::max(y1, int(px[i].y()) + 1);
  }
  if (x1 < 0) return s;
  HAIR_ASSIGN_OR_RETURN(JpegRegion region, dslr(x0, y0, x1 - x0 + 1, y1 - y0 + 1));
  if (region.pixels.size() != size_t(region.width) * region.height * 3)
    return Internal("DSLR region reader returned " + std::to_string(region.pixels.size()) + " bytes for a " + std::to_string(region.width) + "x" +
                    std::to_string(region.height) + " RGB rectangle");
  s.region_x0 = region.x0, s.region_y0 = region.y0, s.region_width = region.width, s.region_height = region.height;
  auto at = [&](int x, int y, int ch) -> float {
    x = std::clamp(x - region.x0, 0, region.width - 1), y = std::clamp(y - region.y0, 0, region.height - 1);
    return region.pixels[(size_t(y) * region.width + x) * 3 + ch];
  };
  for (size_t i = 0; i < n; ++i) {
    if (zd[i] < 0) continue;
    const int x = int(px[i].x()), y = int(px[i].y());
    const float ax = px[i].x() - x, ay = px[i].y() - y;
    for (int ch = 0; ch < 3; ++ch) {
      const float v =
          (1 - ax) * (1 - ay) * at(x, y, ch) + ax * (1 - ay) * at(x + 1, y, ch) + (1 - ax) * ay * at(x, y + 1, ch) + ax * ay * at(x + 1, y + 1, ch);
      c.dslr_colors[i][ch] = uint8_t(std::clamp(std::lround(v), 0l, 255l));
    }
    c.dslr_seen[i] = 1;
    ++s.seen;
  }
  return s;
}

}  // namespace

std::string DslrTextureSummary::BriefReport() const {
  return "DSLR texture: " + std::to_string(seen) + " points seen, " + std::to_string(hidden) + " hidden, " + std::to_string(outside) + " outside; " +
         StageSummary::BriefReport();
}

Result<DslrTextureSummary> ProjectDslrTexture(const DslrTextureOptions& o, const StationCalibration& cal, const DslrRegionReader& dslr,
                                              StationCloud& c) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  HAIR_ASSIGN_OR_RETURN(DslrTextureSummary s, SampleDslrTexture(o, cal, dslr, c));
  s.termination = Termination::kConverged;
  s.message = dslr ? "sampled the DSLR still" : "no DSLR still";
  s.time_s = watch.ElapsedS();
  return s;
}

}  // namespace hair::fusion
