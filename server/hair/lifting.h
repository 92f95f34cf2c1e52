// The 2D<->3D mapping of one station and what stands on it (thesis §3.3.2, §4.1.3, §4.3.1,
// §6.2.1): a station's cloud z-buffered into its DSLR image, the 3D hair points of a DSLR hair
// mask (Table 3), and 2D strands lifted to 3D with the nearby search where a pixel has no depth
// (Tables 4 and 6).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands {

enum class DslrMapping {
  // Every point through the projective DSLR model (rig -> station -> RGB -> DSLR, the DSLR's
  // intrinsics with distortion), z-buffered on a fine grid; a pixel lifts onto its DSLR ray at the
  // depth of the surface its neighbouring points span.
  kProjective,
  // The thesis's mapping (§3.3.2): the DSLR image reduced to a 640x480 grid, the Kinect's
  // resolution; a pixel lifts to the one point its grid cell holds (the nearest surface's).
  kThesis640,
};
const char* DslrMappingName(DslrMapping m);
Result<DslrMapping> ParseDslrMapping(const std::string& name);  // "projective" or "thesis640"

struct DslrPointMapOptions {
  DslrMapping mapping = DslrMapping::kProjective;
  // kProjective: side of the z-buffer's square cells, DSLR px, 1..64 (memory: 4 px cells hold a
  // 4752x3168 image in 0.94 M cells).
  int cell_px = 4;
  // kProjective: radius of the disc each point covers in the z-buffer, DSLR px (> 0); 0 = from the
  // cloud's own spacing (its points' k-nearest-neighbour density projected into the DSLR).
  double splat_radius_px = 0;
  // With splat_radius_px 0: the disc's radius as a multiple of the projected point spacing,
  // 0.3..4 (1 closes the gaps of a regular grid of points, whose farthest pixel is 0.71 away).
  double splat_spacing_factor = 1.0;
  // A point is visible when it lies at most this far behind the nearest surface at its cell,
  // metres along the DSLR axis, > 0 (hair is a layer; the back of the head is 15 cm behind).
  double visibility_tolerance_m = 0.01;
  Status Validate() const;
};

// One station's points as its DSLR sees them. Points are kept in the DSLR camera frame.
class DslrPointMap {
 public:
  static Result<DslrPointMap> Build(const DslrPointMapOptions& options, const StationCalibration& station,
                                    const std::vector<Eigen::Vector3f>& cloud_rig);

  const DslrPointMapOptions& options() const { return options_; }
  const Intrinsics& dslr() const { return dslr_; }
  const RigidTransform& rig_from_dslr() const { return rig_from_dslr_; }
  size_t size() const { return points_dslr_.size(); }
  size_t in_view() const { return in_view_; }
  size_t visible_count() const { return visible_count_; }
  bool visible(size_t i) const { return visible_[i] != 0; }
  // The point's DSLR pixel (undefined when it is not in view) and its DSLR-frame position.
  const Eigen::Vector2f& pixel(size_t i) const { return pixels_[i]; }
  const Eigen::Vector3f& point_dslr(size_t i) const { return points_dslr_[i]; }
  // The point spacing the splat radius came from, metres (0 when splat_radius_px was given), and
  // the radius used, px (at the cloud's median depth for the automatic radius).
  double spacing_m() const { return spacing_m_; }
  double splat_radius_px() const { return splat_radius_px_; }
  // Grid geometry: cells of cell_w x cell_h DSLR px.
  int grid_width() const { return grid_w_; }
  int grid_height() const { return grid_h_; }
  double cell_width_px() const { return cell_w_; }
  double cell_height_px() const { return cell_h_; }
  // Appends the visible points whose pixels lie within radius_px of `pixel` (every visible point of
  // the cells that disc touches, filtered by the distance).
  void VisibleNear(const Eigen::Vector2d& pixel, double radius_px, std::vector<uint32_t>* out) const;
  // The visible points of one cell (kThesis640: at most one).
  void VisibleInCell(int cx, int cy, std::vector<uint32_t>* out) const;
  // The unit ray through a DSLR pixel, DSLR frame (undistorted).
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;

 private:
  DslrPointMapOptions options_;
  Intrinsics dslr_;
  RigidTransform rig_from_dslr_;
  std::vector<Eigen::Vector3f> points_dslr_;
  std::vector<Eigen::Vector2f> pixels_;
  std::vector<uint8_t> visible_;
  size_t in_view_ = 0, visible_count_ = 0;
  double spacing_m_ = 0, splat_radius_px_ = 0;
  int grid_w_ = 0, grid_h_ = 0;
  double cell_w_ = 1, cell_h_ = 1;
  std::vector<uint32_t> cell_start_;   // CSR over cells: visible points of cell c are
  std::vector<uint32_t> cell_points_;  // cell_points_[cell_start_[c] .. cell_start_[c + 1])
};

// ---- 3D hair points of one view (§4.1.3, Table 3) ----

struct HairPointsOptions {
  DslrPointMapOptions map;
  Status Validate() const;
};

struct HairPointsSummary : StageSummary {
  HairPointsSummary() { message = "ExtractHairPoints was not called."; }
  int station_id = 0;
  size_t cloud_points = 0;    // the original cloud (Table 3's right column)
  size_t in_view_points = 0;  // of those, the ones that project into the DSLR image
  size_t visible_points = 0;  // of those, the ones on the nearest surface (z-buffer)
  size_t hair_points = 0;     // of those, the ones inside the hair mask (Table 3's "points")
  size_t hair_pixels = 0;     // the mask's hair pixels at full resolution (Table 3's "pixels")
  // The mask at the thesis's 640x480 (a cell is hair when its centre pixel is), and how many of
  // those cells hold a hair point: the thesis's points/pixels compare at this scale.
  size_t hair_cells_640 = 0;
  size_t hair_cells_640_with_point = 0;
  std::string BriefReport() const;
};

struct HairPointsResult {
  std::vector<uint32_t> indices;            // into the cloud, ascending
  std::vector<Eigen::Vector3f> points_rig;  // the hair points, rig frame
  HairPointsSummary summary;
};

// `dslr_hair_mask` may be the DSLR's size or a reduction with the same aspect (within 1 %).
// Errors: invalid options, an empty mask, or a mask of another aspect than the DSLR.
Result<HairPointsResult> ExtractHairPoints(const HairPointsOptions& options, const StationCalibration& station,
                                           const std::vector<Eigen::Vector3f>& cloud_rig, const Mask& dslr_hair_mask);

// ---- Lifting 2D strands to 3D (§4.3.1, §6.2.1, Tables 4 and 6) ----

// How a kProjective lift turns the points around a pixel into a 3D point.
enum class SurfaceEstimate {
  kPlane,         // the DSLR ray meets the plane fitted through them (least squares)
  kMedianDepth,   // the DSLR ray at their median depth
  kNearestPoint,  // the point nearest the pixel itself (what the thesis's mapping gives)
};
const char* SurfaceEstimateName(SurfaceEstimate e);
Result<SurfaceEstimate> ParseSurfaceEstimate(const std::string& name);  // "plane", "median", "nearest"

struct LiftOptions {
  DslrPointMapOptions map;
  // kProjective: the surface estimate at a pixel. On the simulated sessions the median depth
  // lifts true strand points closest (median 1.1-1.4 mm against 1.4-1.7 mm for the plane, whose
  // fit through a few noisy hair points tilts, and 1.6-2.0 mm for the nearest point).
  SurfaceEstimate surface = SurfaceEstimate::kMedianDepth;
  // kProjective: only the candidates within this depth of the one nearest the pixel enter the
  // estimate, metres along the DSLR axis (0 = all): at a depth edge a pixel keeps to one side.
  double layer_band_m = 0.005;
  // Resample each 2D strand every this much arc length before lifting, DSLR px, 0 or 0.5..50
  // (0 = lift the given control points only).
  double sample_step_px = 3.0;
  // kProjective: a pixel lifts directly when visible points lie within this of it, px (> 0);
  // 0 = surface_window_factor times the map's splat radius (0.1..4). A small window keeps a
  // direct lift local (hair's depth is rough at the DSLR's scale); the nearby search, which
  // checks depth against the strand, lifts the rest.
  double surface_window_px = 0;
  double surface_window_factor = 0.6;
  // The nearby search (§6.2.1) where a pixel has no direct surface: rings out to this radius,
  // DSLR px (0 = no fallback), growing by ring_step_px (> 0). 12 px (about 3.5 mm at 1.2 m): a
  // small hole takes the depth of the hair around it, but farther out the surface beside a pixel
  // is another curl or layer; on curly-2 40 px gave P(2 mm, 20°) 0.52, 12 px 0.54, none 0.57,
  // at a recall of 0.70, 0.70 and 0.69.
  double fallback_radius_px = 12;
  double ring_step_px = 4;
  // A fallback keeps only candidates within this depth of the strand's neighbouring direct
  // points (see fallback_without_reference where the strand has none), metres along the DSLR
  // axis (> 0): it must not jump onto the background or another layer.
  double max_depth_jump_m = 0.015;
  // A sample with no lift within reference_window_px along its strand takes the front-most
  // surface within the radius when this is set, and is dropped otherwise: such a run is likely
  // hidden from the Kinect, and the front-most surface near it is then the face or hair in front
  // (front view of the simulated sessions: 22 % of the true visible points, p90 error 113 mm).
  bool fallback_without_reference = false;
  // The neighbouring direct points the fallback's reference depth comes from lie within this
  // arc length along the strand, px (> 0).
  double reference_window_px = 60;
  // Consecutive lifted points farther apart than this along the DSLR axis split the strand, metres (> 0).
  double split_depth_jump_m = 0.015;
  // The depth along each piece is regularised: the DSLR fixes a lifted point across its ray to a
  // fraction of a millimetre, but the depth comes from the Kinect cloud, whose noise (millimetres,
  // independent from one sample to the next) zigzags the strand along the ray and turns its
  // tangents. Each point's depth becomes a robust local quadratic fit (tricube weights, two
  // bisquare reweightings) of the piece's depths within this arc length either side, metres
  // (0 = off, else 0.0005..0.05); its pixel stays where the 2D strand put it. 8 mm: on the
  // simulated sessions the lifted pieces' P(2 mm, 20°) went from 0.39 to 0.61 (curly, 4 mm: 0.54,
  // 12 mm: 0.62, while a window much longer than a curl's half period would flatten it).
  double depth_fit_half_window_m = 0.008;
  // In that fit a point the nearby search lifted counts this much against a direct one (0..1):
  // its depth comes from a surface beside the pixel, not at it.
  double fallback_fit_weight = 0.25;
  // A run of dropped samples longer than this arc length splits the strand instead of being
  // bridged, px (>= 0).
  double max_gap_px = 20;
  // Pieces with fewer lifted points are dropped (>= 1).
  int min_points = 3;
  Status Validate() const;
};

struct LiftSummary : StageSummary {
  LiftSummary() { message = "LiftStrands was not called."; }
  int station_id = 0;
  // Table 4: 2D strands and their points against 3D strands and their points.
  size_t strands_2d = 0, points_2d = 0;
  size_t strands_3d = 0, points_3d = 0;
  size_t samples_2d = 0;          // after resampling
  size_t lifted_direct = 0;       // samples with a surface at the pixel
  size_t lifted_fallback = 0;     // samples lifted by the nearby search
  size_t dropped_no_surface = 0;  // samples with no surface within the fallback radius
  size_t strands_split = 0;       // 2D strands that became more than one 3D piece
  size_t pieces_too_short = 0;    // pieces dropped under min_points
  size_t strands_lost = 0;        // 2D strands with no 3D piece
  size_t cloud_points = 0, visible_points = 0;
  double fallback_share() const { return lifted_direct + lifted_fallback ? double(lifted_fallback) / double(lifted_direct + lifted_fallback) : 0; }
  std::string BriefReport() const;
};

struct LiftResult {
  std::vector<Strand> strands;  // rig frame, metres, root to tip as the 2D strands ran
  // Per 3D strand: the index of its 2D strand; per point, where along the 2D strand it was
  // lifted from (a fractional control-point index: 2.5 is half way from point 2 to point 3) and
  // whether the nearby search lifted it.
  std::vector<int> source_strand;
  std::vector<std::vector<float>> source_index;
  std::vector<std::vector<uint8_t>> fallback;
  LiftSummary summary;
};

// Errors: invalid options, or a 2D strand with a non-finite point (named by index).
Result<LiftResult> LiftStrands(const LiftOptions& options, const StationCalibration& station, const std::vector<Eigen::Vector3f>& cloud_rig,
                               const std::vector<Strand2d>& strands);
// The same on a map already built (its options replace options.map).
Result<LiftResult> LiftStrands(const LiftOptions& options, const DslrPointMap& map, int station_id, const std::vector<Strand2d>& strands);

// Every keep_one_in-th point, from the first (Table 6: 1, 2, 3, 4 keep 1, 1/2, 1/3, 1/4); keep_one_in >= 1.
std::vector<Eigen::Vector3f> ThinCloud(const std::vector<Eigen::Vector3f>& cloud, int keep_one_in);

}  // namespace hair::strands
