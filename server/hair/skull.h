// The skull the hair grows from (thesis §4.2): the thesis's sphere from the hair cloud's extent
// (4.1)-(4.4), and a robust fit of a sphere and an axis-aligned ellipsoid to the head surface the
// hair leaves bare (forehead, temples) and to the hair's inner envelope. Rig frame: +Y up; the
// thesis's depth axis is the rig's Z (front to back), its X is the rig's X (ear to ear).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/hair/types.h"

namespace hair::strands {

// Axes along the rig's X, Y, Z.
struct Ellipsoid {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d semi_axes_m = Eigen::Vector3d::Zero();
};

struct SkullOptions {
  // (4.3), (4.4): the top points group is the hair points within this of the highest, metres
  // (> 0). The thesis writes "MaxY - 1" with no unit; we read it as 1 cm.
  double top_band_m = 0.01;
  // The robust fit starts from the head's cap: the points within this of the highest hair point,
  // whose X and Z extents give the first radius and centre, metres (> 0).
  double cap_height_m = 0.08;
  // The hair's inner envelope: hair points binned by direction from the current centre in bins
  // of this size, degrees (1..30), each bin represented by its point at this percentile of the
  // distance from the centre (0..1; 0 = the innermost, sensitive to stray points).
  double envelope_bin_deg = 6;
  double envelope_percentile = 0.2;
  // Only directions at or above this elevation from the centre count, degrees (-90..90): above
  // the ears the hair lies on the scalp; below, it hangs free of it.
  double envelope_min_elevation_deg = 0;
  // Bare head surface counts at or above this elevation from the centre, degrees (-90..90): the
  // forehead is on the cranium; the brow, eyes, face and neck below it are not (on the simulated
  // sessions 20 put the ellipsoid's centre within 0.7-2.2 mm of the truth, 10 within 3.0-3.4 mm).
  double surface_min_elevation_deg = 20;
  // Points farther than this from the current surface are left out of the next fit, metres (> 0).
  double gate_m = 0.03;
  // Cauchy loss scale of the fits, metres (> 0).
  double loss_scale_m = 0.003;
  // A point within this of the fitted surface is an inlier, metres (> 0).
  double inlier_distance_m = 0.005;
  // The envelope lies a hair-layer thickness t >= 0 outside the skull, fitted with the skull when
  // there are bare-surface points to pin the skull's own radius.
  bool fit_hair_offset = true;
  // Also fit the axis-aligned ellipsoid.
  bool fit_ellipsoid = true;
  // The ellipsoid's Y (up) and Z (front-back) semi-axes are one: seen only above its centre, an
  // ellipsoid trades its height against its centre's, and a head's cranium is about as high above
  // the ears as it is long (the simulator's ICT head: 10.5 and 10.3 cm).
  bool ellipsoid_tie_yz = true;
  // The ellipsoid selects its envelope and bare surface by directions from its own centre, as the
  // sphere does; false keeps the sphere's directions.
  bool ellipsoid_own_directions = true;
  // Rounds of envelope selection and fitting (1..20).
  int rounds = 4;
  // Radii outside this range make the fit a failure, metres (0 < min < max).
  double min_radius_m = 0.04;
  double max_radius_m = 0.2;
  // Fewer points than this for the robust fit is a failure (>= 4).
  int min_points = 20;
  Status Validate() const;
};

struct SkullSummary : StageSummary {
  SkullSummary() { message = "EstimateSkull was not called."; }
  size_t hair_points = 0, surface_points = 0;
  size_t top_points = 0;                             // (4.3), (4.4)'s top points group
  size_t envelope_points = 0;                        // the last round's envelope points
  size_t surface_points_used = 0;                    // the last round's bare-surface points
  size_t sphere_inliers = 0, ellipsoid_inliers = 0;  // of envelope + surface points used
  double sphere_rms_m = 0, ellipsoid_rms_m = 0;      // of the inliers' distances
  double hair_offset_m = 0;                          // the fitted hair-layer thickness (sphere)
  bool ellipsoid_fitted = false;
  std::string BriefReport() const;
};

struct SkullResult {
  Sphere thesis;  // (4.1)-(4.4)
  Sphere robust;
  std::optional<Ellipsoid> ellipsoid;
  SkullSummary summary;
};

// hair_points_rig: the 3D hair points of every view (rig frame); head_surface_rig: head points in
// no hair mask (may be empty). Errors: invalid options or no hair points. Too few points for the
// robust fit, or a radius out of range, is termination kFailed with the thesis's sphere kept.
Result<SkullResult> EstimateSkull(const SkullOptions& options, const std::vector<Eigen::Vector3f>& hair_points_rig,
                                  const std::vector<Eigen::Vector3f>& head_surface_rig);

}  // namespace hair::strands
