// Roots onto the scalp (issue 13 stage 8; thesis §5.1 grows every strand from the scalp): a
// strand whose root end lies off the scalp (its upper part hidden under other hair, or cut off by
// the mask) is extended from that end to the scalp; a root inside the scalp is cut where the
// strand leaves it. The extension either follows the flow of the hair around it (kFlow: hidden
// hair runs with the hair over it, so the path steps along the other strands' mean direction
// near it, always descending a little toward the scalp) or is one smooth curve that leaves the
// strand along its own direction and meets the scalp along the scalp's inward normal (kCurve).
// The added part is extrapolated, not observed: the result gives its arc length per strand. A
// strand that cannot reach the scalp sensibly (its root end turned away from the head, or too
// far from it) is dropped or kept as it is, as the options say.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/skull.h"

namespace hair {
class NearestPoints;
}

namespace hair::strands {

enum class RootPath { kFlow, kCurve };
const char* RootPathName(RootPath p);

struct RootOptions {
  // How an extension runs from the root end to the scalp (see the top of this file).
  RootPath path = RootPath::kFlow;
  // A root within this of the scalp is on it and is not moved, metres (>= 0).
  double on_scalp_m = 5e-4;
  // The root direction is the strand's chord over this arc length from its root end, metres (> 0).
  double direction_arc_m = 0.005;
  // kCurve: the curve meets the scalp below the point this many root heights ahead of the root
  // along the root direction (0: below the root itself; larger: a flatter approach), (>= 0).
  double lead = 1.5;
  // kFlow: the other strands' points within this of the path give its direction, metres (> 0).
  double flow_radius_m = 0.025;
  // kFlow: of those, the nearest this many samples (1..1000; the samples lie 2 mm apart along
  // each strand).
  int flow_samples = 32;
  // kFlow: the path descends toward the scalp at least this steeply, degrees from the scalp's
  // tangent plane (0..90). Real roots leave the scalp at a low angle; steeper flow is followed.
  // Lower makes longer paths that lie closer along the head.
  double min_descent_deg = 20;
  // kFlow: how far the path's direction turns toward the flow's in one step (0..1]: smaller
  // keeps it smoother, 1 follows the flow at once.
  double flow_follow = 0.3;
  // The extension's arc length at most, metres (> 0): a root farther from the scalp is unreachable.
  // Most roots of the simulated sessions sit 4-5 cm off the scalp (the hidden part of a strand
  // that hangs below the head); kFlow's paths run along the head to the scalp, and on wavy-1 a
  // 20 cm gate dropped 26% of the strands, 30 cm 6% (kCurve at 20 cm: 15%).
  double max_extension_m = 0.3;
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
  // Strands attached at once (1..64); the result does not depend on it.
  int threads = 1;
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

// The direction field of the hair, from points sampled along strands with their tangents.
class HairFlow {
 public:
  // Samples every strand of at least 2 points every step_m of arc length (> 0).
  HairFlow(const std::vector<Strand>& strands, double step_m);
  ~HairFlow();
  HairFlow(const HairFlow&) = delete;
  HairFlow& operator=(const HairFlow&) = delete;

  // The mean orientation of the `samples` samples nearest x, those within radius_m and not of
  // strand `self`: the main axis of their tangents' orientation tensor, each weighted by a
  // Gaussian of radius_m / 2. Orientation is unsigned (a strand may have been traced either way);
  // the axis is signed to agree with `along`. False when no sample is near, or the main axis
  // holds under half the weight.
  bool Direction(const Eigen::Vector3d& x, const Eigen::Vector3d& along, size_t self, double radius_m, size_t samples, Eigen::Vector3d* out) const;

 private:
  std::vector<Eigen::Vector3f> points_, tangents_;
  std::vector<size_t> strand_;
  std::unique_ptr<NearestPoints> tree_;
};

// scalp: the skull's ellipsoid (a sphere is one with three equal semi-axes), in the strands'
// frame. Errors: invalid options, a semi-axis <= 0, a non-finite point. Strands of fewer than 2
// distinct points are passed through as unreachable (kTooFar) or dropped. kFlow takes the flow
// from all the input strands.
Result<RootResult> AttachRoots(const RootOptions& options, const std::vector<Strand>& strands, const Ellipsoid& scalp);

// One strand's root (points->front()) onto the scalp; extrapolated_m gets the extension's arc
// length. kFlow follows `flow`, leaving out its strand `self`; without a flow it holds the root
// direction, descending at min_descent_deg.
RootOutcome AttachRoot(const RootOptions& options, const Ellipsoid& scalp, std::vector<Eigen::Vector3d>* points, double* extrapolated_m,
                       const HairFlow* flow = nullptr, size_t self = size_t(-1));

}  // namespace hair::strands
