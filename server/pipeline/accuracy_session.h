// The accuracy stage (issue 14, DESIGN §7): a reconstruction folder scored against the
// simulator's truth/<session>, as hair-eval scores it (both call truth_scores.h), into
// DIR/accuracy.json. Only a simulated session has a truth; the controller runs this stage when
// it is given one.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/eval/mask_metrics.h"
#include "server/pipeline/stage_progress.h"
#include "server/pipeline/truth_scores.h"

namespace hair::pipeline {

struct AccuracyOptions {
  // hair-sim's truth/<session>: strands.hair, visibility.json, head.ply, scene.json, station-N/hair_mask_dslr.png.
  std::filesystem::path truth_dir;
  // The truth's rig calibration; empty: truth_dir/../rig.yaml.
  std::filesystem::path truth_rig;
  // strands.json stage to score; empty: DIR/strands.hair (the final strands, as tables.md scores them).
  std::string strands_stage;
  // Score the strands also against the true points visible from a station (truth_dir/visibility.json).
  bool visible = true;
  // Score the fused cloud's distance to the true surface (DIR/fused.ply; the slowest figure, ~10 s at 30,000 strands).
  bool cloud = true;
  // A render pixel is hair when its alpha is at least this (render_silhouette-N.png, else render_station-N.png), 1..255.
  int render_threshold = 128;
  Status Validate() const;
};

// One view's mask, or its render's silhouette, against the true DSLR hair mask.
struct ViewMaskScore {
  int station_id = 0;
  eval::MaskScore score;
};

struct AccuracySummary : StageSummary {
  std::optional<eval::SurfaceDistanceSummary> cloud;  // fused.ply against the true head, body and hair
  std::vector<std::string> cloud_surfaces;            // the true parts it was measured against
  std::vector<SkullScore> skull;                      // per fit: thesis, robust, scalp, ellipsoid
  double truth_radius_m = 0;
  std::optional<StrandScores> strands;                  // against all (and visible) true points
  std::string strands_source;                           // "strands.hair" or "strands.json:<stage>"
  // The final strands without the root parts the roots stage extrapolated onto the scalp
  // (strands.json's extrapolated_root_m): what the photos and the cloud showed. Absent without
  // strands.json.
  std::optional<StrandScores> observed_strands;
  std::vector<ViewMaskScore> masks;                     // mask-N.png against station-N/hair_mask_dslr.png
  std::vector<ViewMaskScore> renders;                   // the render's silhouette (render_silhouette-N.png), where it exists
  std::optional<ConnectionScores> connections;          // the connection analysis
  std::vector<std::string> missing;                     // inputs not found, so not scored (a person reads them)
  std::vector<std::pair<std::string, double>> times_s;  // wall time per figure ("truth", "cloud", "strands", ...), seconds
  std::string BriefReport() const;
};

struct AccuracyResult {
  AccuracySummary summary;
};

// Scores DIR against the simulator's truth, as hair-eval does: the fused cloud's distance to the true
// surface (mean, RMS, p95 mm), the skull's centre/radius error (thesis, robust sphere, ellipsoid), strand
// precision/recall/F1 at (2 mm, 20°), (3 mm, 30°), (4 mm, 40°) against all and against visible true points,
// each view's mask IoU/precision/recall against the true DSLR hair mask, the render's silhouette IoU
// against the true mask where render_station-N.png exists, and connection accuracy. The strands are
// scored as written and, from strands.json's final stage, without their extrapolated roots
// (observed_strands). Writes DIR/accuracy.json.
// `calibration` is the rig the reconstruction is in (DIR/rig-fused.yaml). Errors: a truth folder or
// file that cannot be read (named), a missing strands output; a missing render or cloud is not
// an error (summary.missing says it).
Result<AccuracyResult> RunAccuracySession(const AccuracyOptions& options, const std::filesystem::path& calibration,
                                          const std::filesystem::path& recon_dir, const StageProgress& progress = {});

// accuracy.json: every figure, with the files they came from.
std::string AccuracySummaryJson(const AccuracyResult& result);

}  // namespace hair::pipeline
