// The multi-view merge (issue 13 stage 8; the thesis keeps each view's strands apart): every
// view's strands, already in the rig frame, into one set; a strand two views both see kept once.
// Roots go onto the scalp after it (roots.h).
#pragma once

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
  std::string BriefReport() const;
};

struct MergeResult {
  std::vector<Strand> strands;
  // Per output strand, the input strands it stands for; the first is the one kept.
  std::vector<std::vector<StrandSource>> sources;
  MergeSummary summary;
};

// Errors: invalid options, a non-finite point.
Result<MergeResult> MergeViews(const MergeOptions& options, const std::vector<std::vector<Strand>>& per_view_rig);

}  // namespace hair::strands
