// One camera's intrinsics from chessboard views (Zhang's method through OpenCV), and the
// extrinsic between two cameras that saw the same boards. Every view that is not used is named
// with the reason. Bad input is an error; too few usable views, or a fit whose RMS says it cannot
// be trusted, is a summary termination (kFailed, kNoConvergence) the caller reads.
#pragma once

#include <string>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/calib/board_views.h"

namespace hair::calib {

struct IntrinsicsOptions {
  // Keep fx = fy.
  bool fix_aspect = false;
  // Fit the sixth-order radial term k3 too; off, it stays 0, which suits all but wide lenses and
  // keeps a few views from trading k3 against k1 and k2.
  bool fit_k3 = false;
  // Fewer views than this after dropping is a kFailed calibration (>= 3).
  int min_views = 4;
  // A view whose own RMS exceeds max(this, 3 x the median view RMS) is dropped and the camera
  // calibrated again without it, pixels (> 0).
  double max_view_rms_px = 1.0;
  // A final RMS above this is kNoConvergence: the model does not fit the corners, pixels (> 0).
  double max_rms_px = 2.0;
  Status Validate() const;
};

struct ViewReport {
  std::string name;
  bool used = false;
  int corners = 0;
  double rms_px = 0;  // this view's reprojection RMS in the final calibration (used views)
  std::string dropped_because;
  // Stereo: the pair's RMS with each camera posing the board on its own (PnP, the intrinsics
  // fixed), pixels; the floor its RMS in the joint solve is measured against.
  double own_rms_px = 0;
};

// termination: kConverged, kNoConvergence (RMS over max_rms_px), kFailed (too few usable views).
struct IntrinsicsSummary : StageSummary {
  IntrinsicsSummary() { message = "CalibrateIntrinsics was not called."; }
  double rms_px = 0;
  int views = 0, used = 0;
  std::string BriefReport() const;
};

struct IntrinsicsResult {
  Intrinsics intrinsics;  // valid when summary.converged()
  std::vector<ViewReport> views;
  // Per used view, in views order: the board's pose in the camera.
  std::vector<std::string> used_names;
  std::vector<RigidTransform> camera_from_board;
  IntrinsicsSummary summary;
};

// Views of different image sizes, or a board that is not valid, are an InvalidArgument.
Result<IntrinsicsResult> CalibrateIntrinsics(const IntrinsicsOptions& options, const std::vector<BoardView>& views, const BoardSpec& board);

// The board's pose in one camera from its corners (PnP, OpenCV's iterative solver).
Result<RigidTransform> BoardPose(const std::vector<Eigen::Vector2d>& corners, const Intrinsics& k, const BoardSpec& board);

struct StereoOptions {
  // Before the joint solve, each pair's relative pose from the two cameras' own poses of its board
  // (PnP): a pair turned by more than this from the pose a majority of the pairs agree on is
  // dropped, degrees (> 0). Corners paired in another order turn it by 90-180 degrees, noise by
  // well under one.
  double max_pair_rotation_deg = 5.0;
  // ... or moved by more than max_pair_translation_m + max_pair_translation_fraction x the
  // consensus baseline, metres (>= 0) and a fraction (>= 0). Lenient: PnP's depth is the least
  // certain part of a single view's pose.
  double max_pair_translation_m = 0.05;
  double max_pair_translation_fraction = 0.25;
  // After the joint solve, a pair whose RMS exceeds max(min_pair_rms_px, pair_rms_factor x the
  // median pair's) is dropped and the extrinsic solved again without it, pixels (> 0), (> 1).
  double min_pair_rms_px = 1.0;
  double pair_rms_factor = 3.0;
  // A final RMS above this is kNoConvergence, pixels (> 0).
  double max_rms_px = 2.0;
  // A final RMS above min_pair_rms_px and above this many times the pairs' own RMS (each camera
  // posing each board alone) means the two cameras' corners disagree; the message says so and
  // names the pairs that fit worst (> 1).
  double disagreement_factor = 3.0;
  Status Validate() const;
};

// termination: kConverged; kNoConvergence (RMS over max_rms_px: the message says whether the two
// cameras' corners disagree, the views fitting well alone, and names the pairs that fit worst);
// kFailed (no view pair: the intrinsics are fixed, so one board seen by both cameras determines
// the extrinsic).
struct StereoSummary : StageSummary {
  StereoSummary() { message = "CalibrateStereo was not called."; }
  double rms_px = 0;
  // The used pairs' RMS with each camera posing each board on its own (PnP), pixels.
  double own_rms_px = 0;
  double baseline_m = 0;
  int pairs = 0;
  // Pairs both cameras saw that were left out because their corners disagree with the others'.
  int dropped_pairs = 0;
  std::string BriefReport() const;
};

struct StereoResult {
  RigidTransform right_from_left;  // valid when summary.converged()
  std::vector<ViewReport> views;   // one per left view, by name
  // The pairs both cameras saw that were dropped because they disagree with the rest (relative
  // pose off the consensus, or RMS far above the others'), with the reason; also in `views`.
  std::vector<ViewReport> dropped;
  StereoSummary summary;
};

// right_from_left maps left-camera points into the right camera. Views pair by name; both
// intrinsics are held fixed. Corners pair by index: BoardView's canonical order. A pair whose
// corners still disagree is dropped and named (StereoResult::dropped) instead of failing the
// set. Invalid options, or image sizes that do not match the intrinsics, are an InvalidArgument.
Result<StereoResult> CalibrateStereo(const StereoOptions& options, const std::vector<BoardView>& left, const std::vector<BoardView>& right,
                                     const Intrinsics& left_k, const Intrinsics& right_k, const BoardSpec& board);

}  // namespace hair::calib
