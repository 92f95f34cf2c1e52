// Distance from a reconstructed cloud to the true surface (DESIGN §7): mean, RMS, 95th percentile.
#pragma once

#include <string>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"

namespace hair::eval {

struct TrueSurface {
  TriangleMesh mesh;            // head (and any other solid), metres
  std::vector<Strand> strands;  // hair centre lines, metres
  double fibre_radius_m = 40e-6;
};

struct SurfaceDistanceOptions {
  // Candidate samples examined per point (samples lie on every triangle, at most 1 cm apart);
  // the distance is exact to the triangles they belong to.
  int triangle_candidates = 16;
  // Strand centre lines are sampled at this spacing to find candidate segments, metres.
  double strand_step_m = 0.0005;
  // Points farther than this from any surface count as outliers (reported, and kept in the statistics), metres.
  double outlier_m = 0.02;
  Status Validate() const;
};

struct SurfaceDistanceSummary : StageSummary {
  size_t points = 0;
  double mean_mm = 0, rms_mm = 0, p50_mm = 0, p95_mm = 0, max_mm = 0;
  size_t outliers = 0;
  std::string BriefReport() const;
};

struct SurfaceDistanceResult {
  std::vector<float> distance_m;  // per point
  SurfaceDistanceSummary summary;
};

Result<SurfaceDistanceResult> DistanceToSurface(const SurfaceDistanceOptions& options, const PointCloud& cloud, const TrueSurface& surface);

// Exact distance from p to triangle abc.
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace hair::eval
