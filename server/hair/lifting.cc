#include "server/hair/lifting.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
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

// ---- lifting ----

Status LiftOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(map.Validate());
  if (!(sample_step_px == 0 || (sample_step_px >= 0.5 && sample_step_px <= 50)))
    return InvalidArgument("LiftOptions.sample_step_px " + std::to_string(sample_step_px) + ": expected 0 or 0.5..50");
  if (!(surface_window_px >= 0)) return InvalidArgument("LiftOptions.surface_window_px must be >= 0 (0 = the splat radius)");
  if (!(fallback_radius_px >= 0)) return InvalidArgument("LiftOptions.fallback_radius_px must be >= 0 (0 = no nearby search)");
  if (!(surface_window_factor >= 0.1 && surface_window_factor <= 4)) return InvalidArgument("LiftOptions.surface_window_factor: expected 0.1..4");
  if (!(ring_step_px > 0)) return InvalidArgument("LiftOptions.ring_step_px must be > 0");
  if (!(layer_band_m >= 0)) return InvalidArgument("LiftOptions.layer_band_m must be >= 0 (0 = every candidate)");
  if (!(max_depth_jump_m > 0)) return InvalidArgument("LiftOptions.max_depth_jump_m must be > 0");
  if (!(reference_window_px > 0)) return InvalidArgument("LiftOptions.reference_window_px must be > 0");
  if (!(split_depth_jump_m > 0)) return InvalidArgument("LiftOptions.split_depth_jump_m must be > 0");
  if (!(depth_fit_half_window_m == 0 || (depth_fit_half_window_m >= 0.0005 && depth_fit_half_window_m <= 0.05)))
    return InvalidArgument("LiftOptions.depth_fit_half_window_m " + std::to_string(depth_fit_half_window_m) + ": expected 0 or 0.0005..0.05 m");
  if (!(fallback_fit_weight >= 0 && fallback_fit_weight <= 1)) return InvalidArgument("LiftOptions.fallback_fit_weight: expected 0..1");
  if (!(max_gap_px >= 0)) return InvalidArgument("LiftOptions.max_gap_px must be >= 0");
  if (min_points < 1) return InvalidArgument("LiftOptions.min_points must be >= 1");
  return Status::Ok();
}

std::string LiftSummary::BriefReport() const {
  std::ostringstream s;
  s << StageSummary::BriefReport() << ": station " << station_id << ", 2D " << strands_2d << "/" << points_2d << " -> 3D " << strands_3d << "/"
    << points_3d << " (strands/points), " << lifted_fallback << " of " << (lifted_direct + lifted_fallback) << " lifted points by the nearby search, "
    << dropped_no_surface << " samples with no surface, " << strands_split << " strands split, " << strands_lost << " lost";
  return s.str();
}

namespace {

struct Sample {
  Eigen::Vector2d pixel;
  float index = 0;  // fractional control-point index
  double arc = 0;   // arc length from the strand's start, px
  bool lifted = false, fallback = false;
  Eigen::Vector3d p_dslr = Eigen::Vector3d::Zero();
};

std::vector<Sample> Resample(const Strand2d& s, double step) {
  std::vector<Sample> out;
  const auto& p = s.points;
  if (p.empty()) return out;
  double arc = 0;
  out.push_back({p[0], 0.f, 0.0});
  double next = step;
  for (size_t i = 1; i < p.size(); ++i) {
    const double len = (p[i] - p[i - 1]).norm();
    if (step > 0) {
      while (next < arc + len) {
        const double f = (next - arc) / len;
        out.push_back({p[i - 1] + f * (p[i] - p[i - 1]), float(i - 1 + f), next});
        next += step;
      }
    }
    arc += len;
    if (step == 0 || i + 1 == p.size()) {
      if (step > 0 && arc - out.back().arc < 1e-6) continue;
      out.push_back({p[i], float(i), arc});
    }
  }
  return out;
}

// kProjective: where the DSLR ray meets the surface the candidates span: the plane through them
// (least squares) when they span one the ray is not grazing, else their depth weighted by
// closeness to the pixel. DSLR frame.
Eigen::Vector3d SurfaceOnRay(const DslrPointMap& map, const Eigen::Vector2d& pixel, const std::vector<uint32_t>& cand, double tolerance_m) {
  const Eigen::Vector3d ray = map.Ray(pixel);
  double zmin = 1e30, zmax = -1e30;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (uint32_t i : cand) {
    const Eigen::Vector3d p = map.point_dslr(i).cast<double>();
    c += p;
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  c /= double(cand.size());
  if (cand.size() >= 3) {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (uint32_t i : cand) {
      const Eigen::Vector3d d = map.point_dslr(i).cast<double>() - c;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / double(cand.size()));
    const Eigen::Vector3d normal = eig.eigenvectors().col(0);
    const double spread2 = eig.eigenvalues()(1);  // the candidates must span two directions
    const double cosine = normal.dot(ray);
    if (spread2 > 1e-8 && std::abs(cosine) > 0.2) {
      const double t = normal.dot(c) / cosine;
      const Eigen::Vector3d p = ray * t;
      if (p.z() >= zmin - tolerance_m && p.z() <= zmax + tolerance_m) return p;
    }
  }
  double wz = 0, w = 0;
  for (uint32_t i : cand) {
    const double wi = 1.0 / (1.0 + (map.pixel(i).cast<double>() - pixel).norm());
    wz += wi * map.point_dslr(i).z();
    w += wi;
  }
  return ray * ((wz / w) / ray.z());
}

// The thesis's choice: the candidate nearest the pixel, the cloud point itself.
Eigen::Vector3d NearestCandidate(const DslrPointMap& map, const Eigen::Vector2d& pixel, const std::vector<uint32_t>& cand) {
  uint32_t best = cand[0];
  float best_d = 1e30f;
  for (uint32_t i : cand) {
    const float d = (map.pixel(i) - pixel.cast<float>()).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return map.point_dslr(best).cast<double>();
}

// The 3D point of a pixel from its candidates: the thesis's mapping takes the nearest point;
// kProjective applies the surface estimate. (Keeping only the front-most layer of the candidates
// was tried and lifted the simulator's true strand points worse: stray points lie in front.)
Eigen::Vector3d Estimate(const LiftOptions& o, const DslrPointMap& map, const Eigen::Vector2d& pixel, std::vector<uint32_t>* cand) {
  if (map.options().mapping == DslrMapping::kThesis640) return NearestCandidate(map, pixel, *cand);
  if (o.layer_band_m > 0) {
    const double anchor = NearestCandidate(map, pixel, *cand).z();
    cand->erase(std::remove_if(cand->begin(), cand->end(), [&](uint32_t i) { return std::abs(map.point_dslr(i).z() - anchor) > o.layer_band_m; }),
                cand->end());
  }
  switch (o.surface) {
    case SurfaceEstimate::kPlane: return SurfaceOnRay(map, pixel, *cand, map.options().visibility_tolerance_m);
    case SurfaceEstimate::kNearestPoint: return NearestCandidate(map, pixel, *cand);
    case SurfaceEstimate::kMedianDepth: break;
  }
  std::vector<float> z;
  for (uint32_t i : *cand) z.push_back(map.point_dslr(i).z());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  const Eigen::Vector3d ray = map.Ray(pixel);
  return ray * (double(z[z.size() / 2]) / ray.z());
}

// The depths z (DSLR frame) of one piece's samples, at arc lengths s (metres), regularised as
// LiftOptions.depth_fit_half_window_m says: per sample a weighted least-squares quadratic in the arc
// length over the samples within h of it (tricube weights times the prior weights w), twice
// reweighted by Tukey's bisquare on the residuals of the previous pass (scale: 1.4826 times their
// median absolute value over the piece, at least 0.3 mm). Pieces of fewer than 3 samples are left.
std::vector<double> FitDepthAlongPiece(const std::vector<double>& s, const std::vector<double>& z, const std::vector<double>& w, double h) {
  const size_t n = z.size();
  if (n < 3 || h <= 0) return z;
  std::vector<double> fit = z, robust(n, 1.0), resid(n);
  for (int pass = 0; pass < 3; ++pass) {
    if (pass > 0) {
      for (size_t i = 0; i < n; ++i) resid[i] = std::abs(z[i] - fit[i]);
      std::vector<double> r = resid;
      std::nth_element(r.begin(), r.begin() + n / 2, r.end());
      const double scale = std::max(1.4826 * r[n / 2], 0.0003), c = 4.685 * scale;
      for (size_t i = 0; i < n; ++i) {
        const double u = resid[i] / c;
        robust[i] = u < 1 ? (1 - u * u) * (1 - u * u) : 0;
      }
    }
    std::vector<double> next(n);
    size_t lo = 0, hi = 0;
    for (size_t i = 0; i < n; ++i) {
      while (s[i] - s[lo] > h) ++lo;
      while (hi + 1 < n && s[hi + 1] - s[i] <= h) ++hi;
      // Normal equations of z ~ a + b t + c t^2, t = (s_j - s_i) / h.
      Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
      Eigen::Vector3d atz = Eigen::Vector3d::Zero();
      double wsum = 0, wz = 0;
      int used = 0;
      for (size_t j = lo; j <= hi; ++j) {
        const double t = (s[j] - s[i]) / h, a = 1 - std::abs(t * t * t);
        const double wj = a * a * a * w[j] * robust[j];
        if (wj <= 0) continue;
        const Eigen::Vector3d row(1, t, t * t);
        ata += wj * row * row.transpose();
        atz += wj * z[j] * row;
        wsum += wj;
        wz += wj * z[j];
        ++used;
      }
      if (wsum <= 0) {
        next[i] = fit[i];
        continue;
      }
      next[i] = wz / wsum;
      if (used >= 3) {
        Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
        if (ldlt.info() == Eigen::Success && ldlt.isPositive() && std::abs(ldlt.vectorD().minCoeff()) > 1e-9 * wsum) {
          const Eigen::Vector3d coef = ldlt.solve(atz);
          // A quadratic is trusted only near the window's weighted mean depth (1 cm).
          if (coef.allFinite() && std::abs(coef(0) - next[i]) < 0.01) next[i] = coef(0);
        }
      }
    }
    fit = std::move(next);
  }
  return fit;
}

}  // namespace

Result<LiftResult> LiftStrands(const LiftOptions& o, const StationCalibration& station, const std::vector<Eigen::Vector3f>& cloud_rig,
                               const std::vector<Strand2d>& strands) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_ASSIGN_OR_RETURN(DslrPointMap map, DslrPointMap::Build(o.map, station, cloud_rig));
  HAIR_ASSIGN_OR_RETURN(LiftResult r, LiftStrands(o, map, station.station_id, strands));
  r.summary.time_s = watch.ElapsedS();
  return r;
}

Result<LiftResult> LiftStrands(const LiftOptions& o, const DslrPointMap& map, int station_id, const std::vector<Strand2d>& strands) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  for (size_t s = 0; s < strands.size(); ++s)
    for (size_t i = 0; i < strands[s].points.size(); ++i)
      if (!strands[s].points[i].allFinite())
        return InvalidArgument("LiftStrands: station " + std::to_string(station_id) + ", strand " + std::to_string(s) + ", point " +
                               std::to_string(i) + ": not a finite pixel");
  const bool thesis = map.options().mapping == DslrMapping::kThesis640;
  const double window = o.surface_window_px > 0 ? o.surface_window_px : std::max(1.0, o.surface_window_factor * map.splat_radius_px());
  LiftResult r;
  LiftSummary& sum = r.summary;
  sum.station_id = station_id;
  sum.cloud_points = map.size();
  sum.visible_points = map.visible_count();
  sum.strands_2d = strands.size();
  std::vector<uint32_t> cand, keep;
  for (size_t s = 0; s < strands.size(); ++s) {
    sum.points_2d += strands[s].points.size();
    std::vector<Sample> samples = Resample(strands[s], o.sample_step_px);
    sum.samples_2d += samples.size();
    // Direct lifts.
    for (Sample& q : samples) {
      cand.clear();
      if (thesis) {
        const int cx = int(std::floor((q.pixel.x() + 0.5) / map.cell_width_px())), cy = int(std::floor((q.pixel.y() + 0.5) / map.cell_height_px()));
        map.VisibleInCell(cx, cy, &cand);
      } else {
        map.VisibleNear(q.pixel, window, &cand);
      }
      if (cand.empty()) continue;
      q.p_dslr = Estimate(o, map, q.pixel, &cand);
      q.lifted = true;
      ++sum.lifted_direct;
    }
    // The nearby search (§6.2.1), against the depth of the strand's nearest direct lift.
    if (o.fallback_radius_px > 0) {
      // The reference: the nearer of the next direct lift ahead and the last lift behind (a
      // fallback's too, so a run into a hole carries its surface's depth along).
      std::vector<size_t> direct;
      for (size_t i = 0; i < samples.size(); ++i)
        if (samples[i].lifted) direct.push_back(i);
      std::optional<size_t> behind;
      for (size_t i = 0; i < samples.size(); ++i) {
        Sample& q = samples[i];
        if (q.lifted) {
          behind = i;
          continue;
        }
        // With no lift near it on the strand, the reference (if allowed) is the front-most
        // surface within the whole radius: hair is in front of what shows through its holes.
        std::optional<double> ref;
        double best = o.reference_window_px;
        auto it = std::lower_bound(direct.begin(), direct.end(), i);
        if (it != direct.end() && samples[*it].arc - q.arc <= best) {
          best = samples[*it].arc - q.arc;
          ref = samples[*it].p_dslr.z();
        }
        if (behind && q.arc - samples[*behind].arc <= best) ref = samples[*behind].p_dslr.z();
        if (!ref && !o.fallback_without_reference) continue;
        if (!ref) {
          cand.clear();
          map.VisibleNear(q.pixel, o.fallback_radius_px, &cand);
          if (cand.empty()) continue;
          double front = 1e30;
          for (uint32_t c : cand) front = std::min<double>(front, map.point_dslr(c).z());
          ref = front;
        }
        const double start = thesis ? o.ring_step_px : window + o.ring_step_px;
        for (double radius = start;; radius += o.ring_step_px) {
          radius = std::min(radius, o.fallback_radius_px);
          cand.clear();
          map.VisibleNear(q.pixel, radius, &cand);
          if (!cand.empty()) {
            const double zref = *ref;
            keep.clear();
            for (uint32_t c : cand)
              if (std::abs(map.point_dslr(c).z() - zref) <= o.max_depth_jump_m) keep.push_back(c);
            if (!keep.empty()) {
              q.p_dslr = Estimate(o, map, q.pixel, &keep);
              q.lifted = q.fallback = true;
              behind = i;
              ++sum.lifted_fallback;
              break;
            }
          }
          if (radius >= o.fallback_radius_px) break;
        }
      }
    }
    // Pieces: a long run of dropped samples or a jump in depth splits the strand.
    int pieces = 0;
    Strand piece;
    std::vector<float> index;
    std::vector<uint8_t> fallback;
    auto flush = [&]() {
      if (piece.points.empty()) return;
      if (int(piece.points.size()) >= o.min_points) {
        sum.points_3d += piece.points.size();
        r.strands.push_back(std::move(piece));
        r.source_strand.push_back(int(s));
        r.source_index.push_back(std::move(index));
        r.fallback.push_back(std::move(fallback));
        ++pieces;
      } else {
        ++sum.pieces_too_short;
      }
      piece = Strand();
      index.clear();
      fallback.clear();
    };
    // The samples of the current piece; its depths are regularised (depth_fit_half_window_m) when it ends.
    std::vector<const Sample*> run;
    auto end_run = [&]() {
      if (run.empty()) return;
      std::vector<double> depth_z, weight, arc_m;
      for (size_t k = 0; k < run.size(); ++k) {
        // Arc length across the ray, metres: the pixel arc times the depth over the focal length.
        const double m_per_px = run[k]->p_dslr.z() / map.dslr().fx;
        arc_m.push_back(k == 0 ? 0.0 : arc_m.back() + (run[k]->arc - run[k - 1]->arc) * m_per_px);
        depth_z.push_back(run[k]->p_dslr.z());
        weight.push_back(run[k]->fallback ? o.fallback_fit_weight : 1.0);
      }
      const std::vector<double> fitted =
          o.depth_fit_half_window_m > 0 && !thesis ? FitDepthAlongPiece(arc_m, depth_z, weight, o.depth_fit_half_window_m) : depth_z;
      for (size_t k = 0; k < run.size(); ++k) {
        const Sample& q = *run[k];
        const Eigen::Vector3d ray = map.Ray(q.pixel);
        const Eigen::Vector3d p_dslr = fitted[k] > 0 && fitted[k] != depth_z[k] ? Eigen::Vector3d(ray * (fitted[k] / ray.z())) : q.p_dslr;
        const Eigen::Vector3d p = map.rig_from_dslr() * p_dslr;
        piece.points.push_back({float(p.x()), float(p.y()), float(p.z())});
        index.push_back(q.index);
        fallback.push_back(q.fallback ? 1 : 0);
      }
      run.clear();
      flush();
    };
    const Sample* prev = nullptr;
    bool dropped_since = false;
    for (const Sample& q : samples) {
      if (!q.lifted) {
        ++sum.dropped_no_surface;
        dropped_since = true;
        continue;
      }
      if (prev && ((dropped_since && q.arc - prev->arc > o.max_gap_px) || std::abs(q.p_dslr.z() - prev->p_dslr.z()) > o.split_depth_jump_m))
        end_run();
      run.push_back(&q);
      prev = &q;
      dropped_since = false;
    }
    end_run();
    if (pieces == 0) ++sum.strands_lost;
    if (pieces > 1) ++sum.strands_split;
  }
  sum.strands_3d = r.strands.size();
  sum.termination = Termination::kConverged;
  sum.message = sum.strands_3d ? "strands lifted" : (strands.empty() ? "no 2D strands to lift" : "no 2D strand found a surface to lift onto");
  sum.time_s = watch.ElapsedS();
  return r;
}

std::vector<Eigen::Vector3f> ThinCloud(const std::vector<Eigen::Vector3f>& cloud, int keep_one_in) {
  HAIR_CHECK(keep_one_in >= 1);
  std::vector<Eigen::Vector3f> out;
  out.reserve(cloud.size() / size_t(keep_one_in) + 1);
  for (size_t i = 0; i < cloud.size(); i += size_t(keep_one_in)) out.push_back(cloud[i]);
  return out;
}

}  // namespace hair::strands
