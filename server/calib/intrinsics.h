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

// termination: kConverged, kNoConvergence (RMS over 2 px), kFailed (no view pair: the intrinsics are
// fixed, so one board seen by both cameras determines the extrinsic).
struct StereoSummary : StageSummary {
  StereoSummary() { message = "CalibrateStereo was not called."; }
  double rms_px = 0;
  double baseline_m = 0;
  int pairs = 0;
  std::string BriefReport() const;
};

struct StereoResult {
  RigidTransform right_from_left;  // valid when summary.converged()
  std::vector<ViewReport> views;   // one per left view, by name
  StereoSummary summary;
};

// right_from_left maps left-camera points into the right camera. Views pair by name; both
// intrinsics are held fixed. Image sizes that do not match the intrinsics are an InvalidArgument.
Result<StereoResult> CalibrateStereo(const std::vector<BoardView>& left, const std::vector<BoardView>& right, const Intrinsics& left_k,
                                     const Intrinsics& right_k, const BoardSpec& board);

}  // namespace hair::calib
