// Automatic 2D strands (issue 13, stage 4b, our addition to thesis §4.3): seeds on the ridges of an
// orientation field's confidence, traced both ways along the field with a bend limit, confidence
// hysteresis and an occlusion budget, kept apart by a coverage map; roots at the end nearer the scalp.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/hair/types.h"

namespace hair::strands {

// Lengths are full-resolution px (the mask's), whatever the field's level.
struct TraceOptions {
  // A seed is a field pixel at least this confident (0..1) ...
  double seed_min_confidence = 0.25;
  // ... on a ridge: no pixel across the orientation within this distance is more confident, px
  // (>= 0; at least the next pixel is looked at). 4 px puts no seed on a filter's side lobe beside
  // a lone strand ...
  double ridge_halfwidth_px = 4.0;
  // ... and the most confident such pixel of its square cell of this side, px (> 0).
  double seed_spacing_px = 8.0;
  // Each step moves this far along the field (midpoint rule), px (0.25..20).
  double step_px = 2.0;
  // The field's direction may turn at most this much from one step to the next, degrees (0..90);
  // a sharper turn is another strand crossing, and the strand stops.
  double max_bend_deg = 20.0;
  // Confidence hysteresis (0 <= low <= high <= 1): a strand goes on along the field while the
  // confidence is at least `low`; below it, it goes straight on for at most occlusion_budget_px
  // and resumes only where the confidence is back at `high` and the field turns from its heading
  // by no more than max_bend_deg; otherwise it stops. Wherever it stops, its end is cut back to
  // its last point of `high` confidence (a tip does not trail off into faint texture).
  double high_confidence = 0.15;
  double low_confidence = 0.05;
  // Px a strand may cross at low confidence (behind another strand, a highlight), >= 0.
  double occlusion_budget_px = 12.0;
  // Strands shorter than this are dropped, px (>= 0).
  double min_length_px = 40.0;
  // No strand grows longer than this, px (> min_length_px): a curl traced round forever stops.
  double max_length_px = 4000.0;
  // A strand stops where it would leave the mask (true), or only at the field's border (false).
  bool stop_at_mask_border = true;
  // ... this far inside it, px (>= 0): the filters answer to the mask's outline itself (hair
  // against skin or backdrop), which is not a strand.
  double border_margin_px = 0.0;
  // A kept strand covers the pixels within this distance of it, px (>= 0) ...
  double coverage_radius_px = 5.0;
  // ... and stops a later strand that runs onto them within this angle of its own heading for
  // more than max_covered_steps steps in a row, degrees (0..90); crossing strands pass.
  double coverage_max_angle_deg = 25.0;
  int max_covered_steps = 2;
  // At most this many strands are kept, most confident seeds first (>= 1).
  int max_strands = 20000;
  // The output keeps a control point every this many px along the strand, ends included (0 =
  // every step).
  double output_spacing_px = 4.0;
  Status Validate() const;
};

struct TraceHints {
  // The scalp's centre in the mask's image (the skull centre projected into the DSLR), px; the root
  // is the end nearer it. Without it, the end nearer the top centre of the mask's bounding box.
  std::optional<Eigen::Vector2d> scalp_centre_px;
};

struct TraceSummary : StageSummary {
  int seeds = 0;                   // ridge pixels that qualified as seeds
  int seeds_traced = 0;            // seeds not already covered when their turn came, traced
  int strands = 0;                 // strands kept
  int dropped_short = 0;           // traced but shorter than min_length_px
  int stopped_bend = 0;            // strand ends at the bend limit (two per strand at most)
  int stopped_mask = 0;            // ... at the mask border or the field's
  int stopped_covered = 0;         // ... on another strand
  int stopped_low_confidence = 0;  // ... where the occlusion budget ran out
  int occlusions_crossed = 0;      // low-confidence gaps crossed
  double mean_length_px = 0;       // of the strands kept
  double total_length_px = 0;
  size_t points = 0;  // control points output
};

struct TraceResult {
  std::vector<Strand2d> strands;  // control points in the mask's image, px, root to tip
  TraceSummary summary;
};

// `field` covers the mask's image at any level (field.width / mask.width is the scale, as
// ComputeOrientationField's); `mask` is the full-resolution hair mask the strands stay inside.
// Errors: bad options, an empty field or mask, or sizes that do not agree.
Result<TraceResult> TraceStrands(const TraceOptions& options, const OrientationField& field, const Mask& mask, const TraceHints& hints);

}  // namespace hair::strands
