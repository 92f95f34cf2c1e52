// Oriented-point strand precision, recall and F1 against the true strands (DESIGN §7).
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"

namespace hair::eval {

struct StrandThreshold {
  double distance_m = 0.002;
  double angle_deg = 20;
};

struct StrandMetricsOptions {
  // The literature's three operating points: (2 mm, 20°), (3 mm, 30°), (4 mm, 40°).
  std::vector<StrandThreshold> thresholds{{0.002, 20}, {0.003, 30}, {0.004, 40}};
  // Both strand sets are resampled to this spacing first, so point density does not bias the scores, metres.
  double resample_step_m = 0.001;
  Status Validate() const;
};

struct StrandScore {
  StrandThreshold threshold;
  double precision = 0, recall = 0, f1 = 0;
};

struct StrandMetricsSummary : StageSummary {
  size_t estimate_points = 0, truth_points = 0;
  size_t estimate_strands = 0, truth_strands = 0;
  std::vector<StrandScore> scores;
  std::string BriefReport() const;
};

// A point matches when a point of the other set lies within d and the tangents differ by less than θ.
// Orientation is unsigned: a strand traced tip to root matches its truth.
Result<StrandMetricsSummary> CompareStrands(const StrandMetricsOptions& options, const std::vector<Strand>& estimate,
                                            const std::vector<Strand>& truth);

// Resamples a polyline to points spaced step_m apart along its length (the end point is kept).
Strand ResampleStrand(const Strand& strand, double step_m);

}  // namespace hair::eval
