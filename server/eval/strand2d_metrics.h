// 2D strands against the truth in one DSLR image (issue 13, stage 4b): the true strand points a
// DSLR sees, projected into it, and the share of traced points that lie on one of them with its
// tangent, the 2D form of the oriented-point precision of DESIGN §7.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::eval {

using Polyline2d = std::vector<Eigen::Vector2d>;

struct Strand2dMatchOptions {
  // A point matches when a point of the other set lies within this distance, px (> 0) ...
  double max_distance_px = 5.0;
  // ... whose tangent differs from its own by less than this, degrees (0..90; undirected: root to
  // tip and tip to root match alike).
  double max_angle_deg = 20.0;
  // The true polylines get points added so that none is farther than this from the next, px
  // (> 0, < max_distance_px): a traced point on a true curve then lies near a true point.
  double truth_spacing_px = 2.0;
  Status Validate() const;
};

struct Strand2dScore {
  size_t points = 0;              // traced points with a tangent (strands of 2 or more points)
  size_t matched = 0;             // of those, within distance and angle of a true point
  double precision = 0;           // matched / points
  size_t truth_points = 0;        // true points
  size_t truth_matched = 0;       // true points with a traced point within distance and angle
  double recall = 0;              // truth_matched / truth_points
  double median_distance_px = 0;  // from each traced point to the nearest true point
};

// Both sets are polylines in one image, px; tangents are central differences along each (the
// truth's after densifying).
// With traced_matched, 1 or 0 per traced point with a tangent, in order (polylines of fewer than 2
// points and repeated points are skipped), for drawing. Errors: bad options, or no true point.
Result<Strand2dScore> ScoreStrands2d(const Strand2dMatchOptions& options, const std::vector<Polyline2d>& traced, const std::vector<Polyline2d>& truth,
                                     std::vector<uint8_t>* traced_matched = nullptr);

// The runs of visible points of true strands, projected: visible[i] holds one '0' or '1' per point
// of strands[i] (the simulator's visibility.json); `project` takes a point of the strands' frame to
// the image, or nothing. A run breaks where a point is hidden or does not project.
// Errors: a visibility string of the wrong length, or another count of strings than strands.
Result<std::vector<Polyline2d>> ProjectVisibleStrands(const std::vector<Strand>& strands, const std::vector<std::string>& visible,
                                                      const std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector3d&)>& project);

}  // namespace hair::eval
