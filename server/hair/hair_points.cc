// The DSLR point map (which cloud points each DSLR pixel sees, through the projective model or
// the thesis's 640x480 mapping) and stage 2's hair points. The lifting (stage 5) is in lifting.cc.
#include "server/hair/lifting.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "common/core/stopwatch.h"
#include "common/geometry/camera.h"
#include "common/geometry/nearest_points.h"

namespace hair::strands {

namespace {

constexpr int kThesisGridW = 640, kThesisGridH = 480;

// The median spacing of a cloud's points from their density: the radius r holding the k nearest
// neighbours spans k / density, so the spacing 1 / sqrt(density) is r * sqrt(pi / k). Robust to
// a cloud thinned along one image direction, where the nearest neighbour alone would not be.
double MedianSpacing(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() < 10) return 0;
  constexpr size_t kK = 8;
  NearestPoints tree(points);
  const size_t samples = std::min<size_t>(points.size(), 3000);
  const double stride = double(points.size()) / double(samples);
  std::vector<double> spacing;
  std::vector<uint32_t> nn;
  for (size_t s = 0; s < samples; ++s) {
    const Eigen::Vector3f& q = points[size_t(s * stride)];
    tree.KNearest(q, kK + 1, &nn);  // the first is the point itself
    if (nn.size() < kK + 1) continue;
    spacing.push_back((points[nn.back()] - q).norm() * std::sqrt(M_PI / double(kK)));
  }
  if (spacing.empty()) return 0;
  std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
  return spacing[spacing.size() / 2];
}

}  // namespace

const char* SurfaceEstimateName(SurfaceEstimate e) {
  switch (e) {
    case SurfaceEstimate::kPlane: return "plane";
    case SurfaceEstimate::kMedianDepth: return "median";
    case SurfaceEstimate::kNearestPoint: return "nearest";
  }
  return "?";
}

Result<SurfaceEstimate> ParseSurfaceEstimate(const std::string& name) {
  if (name == "plane") return SurfaceEstimate::kPlane;
  if (name == "median") return SurfaceEstimate::kMedianDepth;
  if (name == "nearest") return SurfaceEstimate::kNearestPoint;
  return InvalidArgument("surface estimate '" + name + "': expected plane, median or nearest");
}

const char* DslrMappingName(DslrMapping m) { return m == DslrMapping::kThesis640 ? "thesis640" : "projective"; }

Result<DslrMapping> ParseDslrMapping(const std::string& name) {
  if (name == "projective") return DslrMapping::kProjective;
  if (name == "thesis640") return DslrMapping::kThesis640;
  return InvalidArgument("DSLR mapping '" + name + "': expected projective or thesis640");
}

Status DslrPointMapOptions::Validate() const {
  if (cell_px < 1 || cell_px > 64) return InvalidArgument("DslrPointMapOptions.cell_px " + std::to_string(cell_px) + ": expected 1..64");
  if (!(splat_radius_px >= 0)) return InvalidArgument("DslrPointMapOptions.splat_radius_px must be >= 0 (0 = from the cloud's spacing)");
  if (!(splat_spacing_factor >= 0.3 && splat_spacing_factor <= 4))
    return InvalidArgument("DslrPointMapOptions.splat_spacing_factor " + std::to_string(splat_spacing_factor) + ": expected 0.3..4");
  if (!(visibility_tolerance_m > 0)) return InvalidArgument("DslrPointMapOptions.visibility_tolerance_m must be > 0");
  return Status::Ok();
}

Result<DslrPointMap> DslrPointMap::Build(const DslrPointMapOptions& o, const StationCalibration& station,
                                         const std::vector<Eigen::Vector3f>& cloud_rig) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Intrinsics& k = station.dslr;
  if (k.width <= 0 || k.height <= 0 || k.fx <= 0 || k.fy <= 0)
    return InvalidArgument("station " + std::to_string(station.station_id) + ": DSLR intrinsics without a size or focal length");
  DslrPointMap m;
  m.options_ = o;
  m.dslr_ = k;
  const RigidTransform dslr_from_rig = station.dslr_from_rgb * station.rgb_from_depth * station.rig_from_station.Inverse();
  m.rig_from_dslr_ = dslr_from_rig.Inverse();
  const size_t n = cloud_rig.size();
  m.points_dslr_.resize(n);
  m.pixels_.assign(n, Eigen::Vector2f(-1, -1));
  m.visible_.assign(n, 0);
  std::vector<uint8_t> in_view(n, 0);
  std::vector<Eigen::Vector3f> view_points;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = dslr_from_rig * cloud_rig[i].cast<double>();
    m.points_dslr_[i] = p.cast<float>();
    if (!std::isfinite(p.z()) || p.z() <= 0) continue;
    std::optional<Eigen::Vector2d> px = Project(k, p);
    if (!px || px->x() < -0.5 || px->y() < -0.5 || px->x() >= k.width - 0.5 || px->y() >= k.height - 0.5) continue;
    m.pixels_[i] = px->cast<float>();
    in_view[i] = 1;
    view_points.push_back(cloud_rig[i]);
  }
  m.in_view_ = view_points.size();

  const bool thesis = o.mapping == DslrMapping::kThesis640;
  if (thesis) {
    m.grid_w_ = kThesisGridW;
    m.grid_h_ = kThesisGridH;
    m.cell_w_ = double(k.width) / kThesisGridW;
    m.cell_h_ = double(k.height) / kThesisGridH;
  } else {
    m.cell_w_ = m.cell_h_ = o.cell_px;
    m.grid_w_ = (k.width + o.cell_px - 1) / o.cell_px;
    m.grid_h_ = (k.height + o.cell_px - 1) / o.cell_px;
  }
  const size_t cells = size_t(m.grid_w_) * m.grid_h_;
  auto cell_of = [&](const Eigen::Vector2f& px) {
    int cx = std::clamp(int(std::floor((px.x() + 0.5) / m.cell_w_)), 0, m.grid_w_ - 1);
    int cy = std::clamp(int(std::floor((px.y() + 0.5) / m.cell_h_)), 0, m.grid_h_ - 1);
    return size_t(cy) * m.grid_w_ + cx;
  };

  // The z-buffer: per cell the nearest surface. kProjective splats each point over a disc so the
  // front surface hides what lies behind its gaps; kThesis640 keeps one point per cell, as the
  // thesis's 640x480 struct does.
  std::vector<float> zbuf(cells, std::numeric_limits<float>::infinity());
  std::vector<uint32_t> owner(thesis ? cells : 0, UINT32_MAX);
  if (!thesis) {
    double spacing = 0;
    if (o.splat_radius_px == 0) {
      spacing = MedianSpacing(view_points);
      m.spacing_m_ = spacing;
    }
    std::vector<float> zs;
    for (size_t i = 0; i < n; ++i) {
      if (!in_view[i]) continue;
      const float z = m.points_dslr_[i].z();
      zs.push_back(z);
      const double r = o.splat_radius_px > 0 ? o.splat_radius_px : std::max(0.5, o.splat_spacing_factor * spacing * k.fx / z);
      const Eigen::Vector2f& px = m.pixels_[i];
      const int x0 = std::max(0, int(std::floor((px.x() + 0.5 - r) / m.cell_w_)));
      const int x1 = std::min(m.grid_w_ - 1, int(std::floor((px.x() + 0.5 + r) / m.cell_w_)));
      const int y0 = std::max(0, int(std::floor((px.y() + 0.5 - r) / m.cell_h_)));
      const int y1 = std::min(m.grid_h_ - 1, int(std::floor((px.y() + 0.5 + r) / m.cell_h_)));
      for (int cy = y0; cy <= y1; ++cy)
        for (int cx = x0; cx <= x1; ++cx) {
          // Distance from the point to the cell's rectangle (pixel coordinates).
          const double lx = cx * m.cell_w_ - 0.5, hx = lx + m.cell_w_, ly = cy * m.cell_h_ - 0.5, hy = ly + m.cell_h_;
          const double dx = std::max({lx - px.x(), 0.0, px.x() - hx}), dy = std::max({ly - px.y(), 0.0, px.y() - hy});
          if (dx * dx + dy * dy > r * r) continue;
          float& zb = zbuf[size_t(cy) * m.grid_w_ + cx];
          zb = std::min(zb, z);
        }
    }
    if (!zs.empty()) {
      std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
      m.splat_radius_px_ = o.splat_radius_px > 0 ? o.splat_radius_px : o.splat_spacing_factor * spacing * k.fx / zs[zs.size() / 2];
    }
    for (size_t i = 0; i < n; ++i)
      if (in_view[i] && m.points_dslr_[i].z() <= zbuf[cell_of(m.pixels_[i])] + o.visibility_tolerance_m) m.visible_[i] = 1;
  } else {
    for (size_t i = 0; i < n; ++i) {
      if (!in_view[i]) continue;
      const size_t c = cell_of(m.pixels_[i]);
      if (m.points_dslr_[i].z() < zbuf[c]) {
        zbuf[c] = m.points_dslr_[i].z();
        owner[c] = uint32_t(i);
      }
    }
    for (uint32_t i : owner)
      if (i != UINT32_MAX) m.visible_[i] = 1;
  }

  // Visible points grouped by cell.
  m.cell_start_.assign(cells + 1, 0);
  for (size_t i = 0; i < n; ++i)
    if (m.visible_[i]) {
      ++m.cell_start_[cell_of(m.pixels_[i]) + 1];
      ++m.visible_count_;
    }
  for (size_t c = 0; c < cells; ++c) m.cell_start_[c + 1] += m.cell_start_[c];
  m.cell_points_.resize(m.visible_count_);
  std::vector<uint32_t> fill(m.cell_start_.begin(), m.cell_start_.end() - 1);
  for (size_t i = 0; i < n; ++i)
    if (m.visible_[i]) m.cell_points_[fill[cell_of(m.pixels_[i])]++] = uint32_t(i);
  return m;
}

void DslrPointMap::VisibleInCell(int cx, int cy, std::vector<uint32_t>* out) const {
  if (cx < 0 || cy < 0 || cx >= grid_w_ || cy >= grid_h_) return;
  const size_t c = size_t(cy) * grid_w_ + cx;
  out->insert(out->end(), cell_points_.begin() + cell_start_[c], cell_points_.begin() + cell_start_[c + 1]);
}

void DslrPointMap::VisibleNear(const Eigen::Vector2d& pixel, double radius_px, std::vector<uint32_t>* out) const {
  const int x0 = std::max(0, int(std::floor((pixel.x() + 0.5 - radius_px) / cell_w_)));
  const int x1 = std::min(grid_w_ - 1, int(std::floor((pixel.x() + 0.5 + radius_px) / cell_w_)));
  const int y0 = std::max(0, int(std::floor((pixel.y() + 0.5 - radius_px) / cell_h_)));
  const int y1 = std::min(grid_h_ - 1, int(std::floor((pixel.y() + 0.5 + radius_px) / cell_h_)));
  const float r2 = float(radius_px * radius_px);
  const Eigen::Vector2f q = pixel.cast<float>();
  for (int cy = y0; cy <= y1; ++cy)
    for (int cx = x0; cx <= x1; ++cx) {
      const size_t c = size_t(cy) * grid_w_ + cx;
      for (uint32_t j = cell_start_[c]; j < cell_start_[c + 1]; ++j) {
        const uint32_t i = cell_points_[j];
        if ((pixels_[i] - q).squaredNorm() <= r2) out->push_back(i);
      }
    }
}

Eigen::Vector3d DslrPointMap::Ray(const Eigen::Vector2d& pixel) const { return PixelRay(dslr_, pixel); }

// ---- hair points ----

Status HairPointsOptions::Validate() const { return map.Validate(); }

std::string HairPointsSummary::BriefReport() const {
  std::ostringstream s;
  s << StageSummary::BriefReport() << ": station " << station_id << ", " << hair_points << " hair points / " << hair_pixels << " hair pixels ("
    << hair_cells_640_with_point << "/" << hair_cells_640 << " at 640x480), cloud " << cloud_points << " (" << visible_points << " visible)";
  return s.str();
}

Result<HairPointsResult> ExtractHairPoints(const HairPointsOptions& o, const StationCalibration& station,
                                           const std::vector<Eigen::Vector3f>& cloud_rig, const Mask& mask) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (mask.empty() || mask.data.size() != size_t(mask.width) * mask.height)
    return InvalidArgument("ExtractHairPoints: station " + std::to_string(station.station_id) +
                           ": the hair mask is empty or its data is not width x height");
  const Intrinsics& k = station.dslr;
  const double sx = double(mask.width) / k.width, sy = double(mask.height) / k.height;
  if (std::abs(sx / sy - 1) > 0.01)
    return InvalidArgument("ExtractHairPoints: station " + std::to_string(station.station_id) + ": hair mask " + std::to_string(mask.width) + "x" +
                           std::to_string(mask.height) + " does not have the DSLR's aspect (" + std::to_string(k.width) + "x" +
                           std::to_string(k.height) + ")");
  HAIR_ASSIGN_OR_RETURN(DslrPointMap map, DslrPointMap::Build(o.map, station, cloud_rig));
  auto hair_at = [&](double u, double v) {
    const int mx = std::clamp(int(std::lround((u + 0.5) * sx - 0.5)), 0, mask.width - 1);
    const int my = std::clamp(int(std::lround((v + 0.5) * sy - 0.5)), 0, mask.height - 1);
    return mask.at(mx, my) != 0;
  };
  HairPointsResult r;
  HairPointsSummary& s = r.summary;
  s.station_id = station.station_id;
  s.cloud_points = cloud_rig.size();
  s.in_view_points = map.in_view();
  s.visible_points = map.visible_count();
  for (uint8_t b : mask.data) s.hair_pixels += b != 0;
  const double cw = double(k.width) / kThesisGridW, ch = double(k.height) / kThesisGridH;
  std::vector<uint8_t> cell_hair(size_t(kThesisGridW) * kThesisGridH, 0);
  for (int cy = 0; cy < kThesisGridH; ++cy)
    for (int cx = 0; cx < kThesisGridW; ++cx)
      if (hair_at((cx + 0.5) * cw - 0.5, (cy + 0.5) * ch - 0.5)) {
        cell_hair[size_t(cy) * kThesisGridW + cx] = 1;
        ++s.hair_cells_640;
      }
  for (size_t i = 0; i < cloud_rig.size(); ++i) {
    if (!map.visible(i)) continue;
    const Eigen::Vector2f& px = map.pixel(i);
    if (!hair_at(px.x(), px.y())) continue;
    r.indices.push_back(uint32_t(i));
    r.points_rig.push_back(cloud_rig[i]);
    const int cx = std::clamp(int((px.x() + 0.5) / cw), 0, kThesisGridW - 1), cy = std::clamp(int((px.y() + 0.5) / ch), 0, kThesisGridH - 1);
    uint8_t& c = cell_hair[size_t(cy) * kThesisGridW + cx];
    if (c == 1) {
      c = 2;
      ++s.hair_cells_640_with_point;
    }
  }
  s.hair_points = r.indices.size();
  s.termination = Termination::kConverged;
  s.message = s.hair_points ? "hair points found" : "no cloud point projects visibly into the hair mask";
  s.time_s = watch.ElapsedS();
  return r;
}

}  // namespace hair::strands
