// Where reconstructed strands start (issue 13 stage 8, "roots attached to the scalp"): each
// strand's root against the true scalp (the truth head's ellipsoid, where the simulator snaps the
// roots) and against the true strands: is it on the scalp, and is it a true strand's root or a
// point down a strand (a piece whose upper part was hidden)?
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/eval/skull_error.h"

namespace hair::eval {

struct RootMetricsOptions {
  // A root is on the scalp within this of the true scalp's surface, metres (> 0).
  double on_scalp_m = 0.002;
  // A strand end matches the true strand whose nearest point lies within this, metres (> 0) ...
  double match_distance_m = 0.004;
  // ... and it is that strand's root when that point lies within this arc length of its root, metres (> 0).
  double root_arc_m = 0.01;
  // The true strands are resampled to this spacing for the search, metres (> 0).
  double truth_step_m = 0.001;
  Status Validate() const;
};

struct RootMetricsSummary : StageSummary {
  size_t strands = 0;
  // The root's signed distance to the true scalp (outside > 0), mm: percentiles 5, 25, 50, 75, 95.
  std::vector<double> distance_percentiles_mm;
  std::vector<int> percentiles{5, 25, 50, 75, 95};
  size_t on_scalp = 0;                                      // |distance| <= on_scalp_m
  size_t within_5mm = 0, within_10mm = 0, within_20mm = 0;  // |distance| <=
  size_t inside = 0;                                        // distance < -on_scalp_m (inside the head)
  size_t matched = 0;                                       // roots with a true point within match_distance_m
  size_t true_roots = 0;                                    // of those, at the matched strand's root (arc <= root_arc_m)
  double median_root_arc_mm = 0;                            // of the matched roots: how far down its true strand the root sits
  size_t reversed = 0;                                      // matched roots whose strand runs against the matched true strand (tip to root)
  size_t tip_at_true_root = 0;                              // strands whose other end is a true root (the wrong end chosen)
  // The same distance for the true strands' own roots (a check that the truth's scalp is the ellipsoid), mm.
  double truth_root_p95_abs_mm = 0;
  std::string BriefReport() const;
};

struct RootMetricsResult {
  std::vector<double> distance_m;  // per estimated strand, its root's signed distance to the true scalp
  std::vector<double> root_arc_m;  // per estimated strand, the matched true point's arc from its root (-1: unmatched)
  RootMetricsSummary summary;
};

// estimate and truth in the truth frame, root first. Errors: invalid options, a head with a
// semi-axis <= 0. Strands of fewer than 2 points are skipped.
Result<RootMetricsResult> ScoreRoots(const RootMetricsOptions& options, const std::vector<Strand>& estimate, const std::vector<Strand>& truth,
                                     const TruthHead& head);

}  // namespace hair::eval

namespace hair::eval {

// The strand without its first arc_m of arc length (the part a stage extrapolated), the cut
// interpolated; the whole strand for arc_m <= 0, an empty one when arc_m reaches its length.
Strand DropRootArc(const Strand& strand, double arc_m);

}  // namespace hair::eval
