// The multi-view merge (issue 13 stage 8; the thesis keeps each view's strands apart): every
// view's strands, already in the rig frame, into one set; a strand two views both see kept once;
// roots attached to the scalp.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands {

enum class DuplicateMerge {
  kAverage,     // the longer strand's points averaged with the nearest points of its duplicates
  kKeepLonger,  // the longer strand kept as it is, its duplicates dropped
};
const char* DuplicateMergeName(DuplicateMerge m);

struct MergeOptions {
  // Strands are resampled to this spacing for the overlap search, metres (> 0) ...
  double sample_step_m = 0.0015;
  // ... and every query_stride-th of those points asks for its neighbours (>= 1): the share of
  // overlapping points is measured on these, the neighbours found among all.
  int query_stride = 4;
  // A point overlaps another strand when one of that strand's points lies within this, metres (> 0) ...
  double overlap_distance_m = 0.003;
  // ... with a tangent within this angle (unsigned: a strand traced the other way still matches), degrees (0, 90].
  double overlap_angle_deg = 30;
  // Two strands are one when at least this share of the shorter's points overlap the longer, (0, 1].
  double min_overlap_share = 0.5;
  DuplicateMerge duplicates = DuplicateMerge::kAverage;
  // Compare strands of the same view too (false: duplicates are looked for across views only).
  bool within_view = false;
  // A root within this of the skull sphere's surface is attached to it: outside, the strand is
  // extended back along its root direction onto the sphere (left unattached when that direction
  // misses the sphere within twice this); inside, the strand is cut where it leaves the sphere.
  // Metres (>= 0; 0 = no attachment).
  double root_attach_distance_m = 0.01;
  // A root closer to the surface than this already is on the scalp and is not moved, metres (>= 0).
  double root_on_scalp_m = 1e-4;
  Status Validate() const;
};

struct StrandSource {
  int view = -1;   // index into per_view_rig
  int index = -1;  // strand index within that view
  bool operator==(const StrandSource&) const = default;
};

struct MergeSummary : StageSummary {
  size_t views = 0;
  size_t strands_in = 0, strands_out = 0;
  size_t dropped = 0;              // fewer than 2 distinct points or zero length
  size_t duplicates_absorbed = 0;  // strands folded into another view's strand
  size_t strands_seen_twice = 0;   // output strands that absorbed at least one duplicate
  size_t roots_on_scalp = 0;       // already within root_on_scalp_m
  size_t roots_extended = 0;       // outside, moved onto the sphere by extension
  size_t roots_trimmed = 0;        // inside, cut where the strand leaves the sphere
  size_t roots_unattached = 0;     // too far from the sphere (or no skull), left as they were
  std::string BriefReport() const;
};

struct MergeResult {
  std::vector<Strand> strands;
  // Per output strand, the input strands it stands for; the first is the one kept.
  std::vector<std::vector<StrandSource>> sources;
  MergeSummary summary;
};

// Errors: invalid options, a non-finite point, or a skull of radius <= 0. Without a skull, roots
// are left and counted as unattached.
Result<MergeResult> MergeViews(const MergeOptions& options, const std::vector<std::vector<Strand>>& per_view_rig, const std::optional<Sphere>& skull);

enum class RootAttachment { kOnScalp, kExtended, kTrimmed, kUnattached };
// The root end (points->front()) moved onto the sphere as MergeOptions describes.
RootAttachment AttachRoot(const Sphere& skull, double attach_distance_m, double on_scalp_m, std::vector<Eigen::Vector3d>* points);

}  // namespace hair::strands
