// Manual strand annotations made from the truth (thesis §4.3's manual path, emulated): per station,
// an operator's ~30 strands traced on the DSLR photo from root to tip, with a hand's noise, so the
// stages after 2D tracing can be run and scored without a person.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "common/io/strand_annotations.h"
#include "common/io/strand_visibility.h"

namespace hair::eval {

struct AnnotationSynthOptions {
  // Strands to annotate per station; fewer when the photo has fewer long visible runs, 1..10000.
  int per_view = 30;
  // Standard deviation of the Gaussian noise on each control point, per axis, pixels, >= 0.
  double noise_px = 2;
  // Spacing of the control points along the strand in the photo, pixels, > 0.
  double spacing_px = 40;
  // Shortest visible run worth annotating, its length in the photo, pixels, >= 0.
  double min_length_px = 150;
  // Hidden gaps of up to this many points inside a visible run are drawn through, as an operator
  // follows a strand past one that crosses it, points, 0..20.
  int bridge_gap_points = 2;
  // Picks spread over the photo: two picks' midpoints are at least this fraction of
  // sqrt(hair area / per_view) apart, relaxed when too few candidates allow it, 0..2.
  double spread_fraction = 0.7;
  uint64_t seed = 1;
  Status Validate() const;
};

// Where one annotated strand came from: points [first_point, last_point] of true strand true_strand.
struct AnnotationSource {
  int station = 0;
  int id = 0;  // the annotated strand's id in its view
  int true_strand = 0;
  int first_point = 0;
  int last_point = 0;
};

struct AnnotationViewSummary {
  int station = 0;
  int candidates = 0;  // visible runs at least min_length_px long in the photo
  int annotated = 0;
  double median_length_px = 0;  // of the annotated strands
  double separation_px = 0;     // the midpoint separation the picks kept
  int clumps = 0;               // distinct clumps among the picks
};

struct AnnotationSynthSummary : StageSummary {
  std::vector<AnnotationViewSummary> views;
  std::string BriefReport() const;
};

struct AnnotationSynthResult {
  StrandAnnotations annotations;
  std::vector<AnnotationSource> sources;  // one per annotated strand, view by view
  AnnotationSynthSummary summary;
};

// `truth` in the rig frame, metres, root to tip; `visibility` per station per true strand per
// point; `clump` the clump of each true strand (empty: each strand its own), at most one pick per
// clump and view. A station of `visibility` that `rig` lacks is an error; one whose photo has no
// long run gets an empty view and kNoConvergence.
Result<AnnotationSynthResult> SynthesizeAnnotations(const AnnotationSynthOptions& options, const RigCalibration& rig,
                                                    const std::vector<Strand>& truth, const StrandVisibility& visibility,
                                                    const std::vector<int>& clump, const std::string& session);

}  // namespace hair::eval
