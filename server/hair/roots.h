// Roots onto the scalp (issue 13 stage 8; thesis §5.1 grows every strand from the scalp): a
// strand whose root end lies off the scalp (its upper part hidden under other hair, or cut off by
// the mask) is extended from that end to the scalp along a smooth curve, one that leaves the
// strand along its own direction and meets the scalp along the scalp's inward normal; a root
// inside the scalp is cut where the strand leaves it. The added part is extrapolated, not
// observed: the result gives its arc length per strand. A strand that cannot reach the scalp
// sensibly (its root end turned away from the head, or too far from it) is dropped or kept as
// it is, as the options say.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/skull.h"

namespace hair::strands {

struct RootOptions {
  // A root within this of the scalp is on it and is not moved, metres (>= 0).
  double on_scalp_m = 5e-4;
  // The root direction is the strand's chord over this arc length from its root end, metres (> 0).
  double direction_arc_m = 0.005;
  // The curve meets the scalp below the point this many root heights ahead of the root along the
  // root direction (0: below the root itself; larger: a flatter approach), (>= 0).
  double lead = 1.5;
  // The extension's arc length at most, metres (> 0): a root farther from the scalp is unreachable.
  // Most roots of the simulated sessions sit 4-5 cm off the scalp (the hidden part of a strand
  // that hangs below the head); 5 cm dropped 64% of wavy-1's strands, 20 cm drops 15%.
  double max_extension_m = 0.2;
  // The root direction may point at most this far from the scalp's inward normal below the root,
  // degrees (0..180): 90 is along the scalp; more turns away from the head, and the strand's
  // missing part would have to turn back to reach it. Such a root is unreachable.
  double max_turn_deg = 110;
  // A root farther inside the scalp than this is unreachable (depth error, or a strand that runs
  // inside the head), metres (> 0); nearer, the strand is cut where it leaves the scalp.
  double max_inside_m = 0.01;
  // The curve is sampled every this much arc length, metres (> 0).
  double sample_step_m = 0.001;
  // Unreachable strands are dropped (true) or kept unattached (false).
  bool drop_unreachable = true;
  Status Validate() const;
};

enum class RootOutcome { kOnScalp, kExtended, kTrimmed, kTooFar, kTurnedAway, kInside };
const char* RootOutcomeName(RootOutcome o);

struct RootSummary : StageSummary {
  RootSummary() { message = "AttachRoots was not called."; }
  size_t strands_in = 0, strands_out = 0;
  size_t on_scalp = 0, extended = 0, trimmed = 0;
  size_t too_far = 0, turned_away = 0, inside = 0;     // unreachable, by reason
  size_t dropped = 0;                                  // unreachable and dropped
  double median_extension_m = 0, max_extension_m = 0;  // of the extended
  std::string BriefReport() const;
};

struct RootResult {
  std::vector<Strand> strands;              // root first
  std::vector<size_t> source;               // per output strand, its input strand
  std::vector<RootOutcome> outcome;         // per output strand
  std::vector<double> extrapolated_root_m;  // per output strand, the extension's arc length (0 unless extended)
  RootSummary summary;
};

// scalp: the skull's ellipsoid (a sphere is one with three equal semi-axes), in the strands'
// frame. Errors: invalid options, a semi-axis <= 0, a non-finite point. Strands of fewer than 2
// distinct points are passed through as unreachable (kTooFar) or dropped.
Result<RootResult> AttachRoots(const RootOptions& options, const std::vector<Strand>& strands, const Ellipsoid& scalp);

// One strand's root (points->front()) onto the scalp; extrapolated_m gets the extension's arc length.
RootOutcome AttachRoot(const RootOptions& options, const Ellipsoid& scalp, std::vector<Eigen::Vector3d>* points, double* extrapolated_m);

}  // namespace hair::strands
