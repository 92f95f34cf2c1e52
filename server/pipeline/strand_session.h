// The strand stage's I/O (issue 13; thesis ch. 4, §5.1): a stored hair session, its rig
// calibration and its fusion folder in; per view masks, overlays and 2D strands, the skull, and
// strands.json / strands.hair out. The algorithms are server/hair's; this file only loads, chains
// them view by view, and writes.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/connection.h"
#include "server/hair/lifting.h"
#include "server/hair/merge.h"
#include "server/hair/orientation.h"
#include "server/hair/roots.h"
#include "server/hair/segmentation.h"
#include "server/hair/skull.h"
#include "server/hair/smoothing.h"
#include "server/hair/trace2d.h"
#include "server/pipeline/stage_progress.h"

namespace hair::pipeline {

enum class SegmentationMethod { kDefault, kThesis };
Result<SegmentationMethod> ParseSegmentationMethod(const std::string& name);  // "default" | "thesis"
const char* SegmentationMethodName(SegmentationMethod m);

struct StrandSessionOptions {
  // Which 2D hair segmentation makes the masks: the rig-seeded default or the thesis's §4.1.
  SegmentationMethod segmentation = SegmentationMethod::kDefault;
  // The operator's annotation file (common/io/strand_annotations.h); empty: automatic 2D strands.
  std::filesystem::path annotations;
  strands::SegmentationOptions segment;
  strands::ThesisSegmentationOptions thesis_segment;
  strands::HeadRegionOptions head_region;
  // Dilation of the fused head region's projection into each DSLR (the segmentation's prior), px (>= 0).
  int head_region_dilate_px = 25;
  strands::HairPointsOptions hair_points;
  strands::SkullOptions skull;
  // The skull's bare head surface: fused points no view's mask calls hair, within this of the
  // thesis's sphere centre, metres (> 0).
  double bare_surface_reach_m = 0.25;
  strands::OrientationOptions orientation;
  strands::TraceOptions trace;
  strands::LiftOptions lift;
  strands::ConnectionOptions connection;
  strands::SmoothingOptions smoothing;
  strands::MergeOptions merge;
  // The merged strands' roots onto the scalp: the skull's ellipsoid (its robust sphere without one).
  strands::RootOptions roots;
  // The cloud fractions of the thesis's Table 6 (lifting from the cloud thinned to 1/k of its points).
  std::vector<int> table6_keep_one_in{1, 2, 3, 4};
  // Overlay PNGs are downscaled to at most this width, px (>= 64).
  int overlay_width_px = 1600;
  // Views processed at once (1..16).
  int threads = 2;
  // Told per view how far the stage is; returning false cancels it (a kCancelled status, nothing
  // written). May be called from the view threads, one call at a time. Empty: no reports.
  StageProgress progress;
  Status Validate() const;
};

// One view's counts: the thesis's Tables 3-5 and what each stage reported.
struct StrandViewReport {
  int station_id = 0;
  size_t cloud_points = 0;                                             // Table 3: the station's cloud (fused/station-N.ply)
  size_t hair_pixels = 0;                                              // Table 3: DSLR pixels in the hair mask
  size_t hair_points = 0;                                              // Table 3: cloud points that project into the mask
  size_t strands_2d = 0, points_2d = 0;                                // Table 4
  size_t strands_3d = 0, points_3d = 0;                                // Table 4: lifted pieces and their points
  size_t fallback_points = 0;                                          // lifted through the nearby search (§6.2.1)
  size_t strands_before_connection = 0, strands_after_connection = 0;  // Table 5
  size_t connections = 0;
  // Table 6: per table6_keep_one_in, the strands and points lifted from the thinned cloud.
  std::vector<std::array<size_t, 4>> table6;  // keep_one_in, cloud points, strands, points
  std::string source_2d;                      // "manual" or "auto"
  double segment_s = 0, orientation_s = 0, trace_s = 0, lift_s = 0, connect_s = 0, smooth_s = 0;
  std::vector<std::string> notes;  // what a person should know (a fallback taken, a stage not converged)
};

struct StrandSessionSummary : StageSummary {
  std::vector<StrandViewReport> views;
  std::vector<std::string> skipped;  // stations left out, and why
  strands::SkullSummary skull;
  strands::MergeSummary merge;
  strands::RootSummary roots;
  size_t final_strands = 0, final_points = 0;
  std::string BriefReport() const;
};

struct StrandSessionResult {
  strands::SkullResult skull;  // centres in the calibration's rig frame; an ellipsoid's axes along the subject frame's
  RigidTransform subject_from_rig;
  std::vector<Strand> final_strands;  // rig frame, metres, root to tip
  // Per final strand, the arc length of its root's extension onto the scalp (extrapolated, not
  // observed; 0 for a root on the scalp as observed), metres.
  std::vector<double> extrapolated_root_m;
  StrandSessionSummary summary;
};

// The frame every stage works in: +Y up (the mean of the stations' camera up directions), origin
// at the point nearest every station's optical axis, +Z toward the first station. A calibration's
// rig frame may be anything (hair-calibrate's is station 1's camera frame, y down).
RigidTransform SubjectFromRig(const RigCalibration& rig);

// The sphere tracing takes its root hint from and connection analysis its (4.5) classes: the
// robust ellipsoid's centre and mean semi-axis when it was fitted (its centre is the better
// estimate: a sphere fitted to the top of a head sits high), else the robust sphere.
strands::Sphere ScalpSphere(const strands::SkullResult& skull);
// The scalp roots attach to: the robust ellipsoid when it was fitted, else the robust sphere.
strands::Ellipsoid ScalpEllipsoid(const strands::SkullResult& skull);

// Runs stages 1-8 on every present station of a hair session, and writes into out_dir:
// mask-<n>.png, overlay-mask-<n>.png, overlay-strands-<n>.png, strands2d.json (the 2D strands in the
// annotation format), hair_cloud.ply, skull.json, strands.json (every stage, with provenance),
// connections.json (per view, the connections made between its lifted pieces, by their index in
// strands.json's "lifted" stage), strands.hair and the summary as strands_summary.json. `fused_dir` is hair-fuse's output
// (station-<n>.ply, fused.ply). Missing inputs are errors that name the file.
Result<StrandSessionResult> RunStrandSession(const StrandSessionOptions& options, const std::filesystem::path& session_dir,
                                             const std::filesystem::path& calibration, const std::filesystem::path& fused_dir,
                                             const std::filesystem::path& out_dir);

// strands_summary.json: the options that matter, every view's tables and times, the skull, the merge.
std::string StrandSummaryJson(const StrandSessionResult& result, const StrandSessionOptions& options);

}  // namespace hair::pipeline
