// How right the connection analysis was (issue 13 stage 6, DESIGN §7): the share of the
// connections made that join two pieces of one true strand, and the share of the joins that
// should have been made and were not.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"

namespace hair::eval {

struct ConnectionAccuracyOptions {
  // A piece point is near a true strand when one of its resampled points lies within this, metres (> 0).
  double assign_distance_m = 0.003;
  // A piece can belong only to a true strand that at least this share of its points are near, (0, 1].
  double min_assigned_share = 0.5;
  // The true strands are resampled to this spacing first, metres (> 0).
  double resample_step_m = 0.001;
  Status Validate() const;
};

// Definitions.
// - Assignment: every piece goes to the true strand its points are nearest on average (the mean,
//   over all its points, of the distance to that strand's nearest resampled point), among the
//   strands near at least min_assigned_share of its points; or to none. The mean, not a vote per
//   point, is what tells apart strands of one clump a millimetre apart under a millimetre of noise.
//   Its position along that strand is the median arc length of its points' nearest true points.
// - A connection made (a, b) is right when a and b are assigned to the same true strand; a piece
//   assigned to none makes every connection it is in wrong.
// - The joins that should be made are the pairs of pieces assigned to one true strand that are
//   consecutive along it (sorted by position). One is missed when no connection made joins the
//   two (in either direction). A connection that skips a piece of its strand is right, and the
//   two consecutive joins it stands in for are missed.
// - right_share = right / made (0 when none made); missed_share = missed / should (0 when none).
struct ConnectionAccuracySummary : StageSummary {
  size_t pieces = 0, pieces_assigned = 0, truth_strands = 0;
  size_t made = 0, right = 0;
  size_t should = 0, missed = 0;
  double right_share = 0, missed_share = 0;
  // Per piece, the true strand it was assigned to, or -1.
  std::vector<int> assignment;
  std::string BriefReport() const;
};

// `connections` are pairs of indices into `pieces`. Errors: invalid options, an index out of
// range, or no true strands.
Result<ConnectionAccuracySummary> MeasureConnectionAccuracy(const ConnectionAccuracyOptions& options, const std::vector<Strand>& pieces,
                                                            const std::vector<std::pair<int, int>>& connections, const std::vector<Strand>& truth);

}  // namespace hair::eval
