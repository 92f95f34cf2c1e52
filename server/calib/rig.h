// The whole rig from calibration sessions (thesis §3.1, §3.3): per station the intrinsics of the
// IR/depth camera, the Kinect RGB camera and the DSLR, the depth-to-RGB and RGB-to-DSLR
// extrinsics, and each station's pose in the rig frame (station 1's frame) from the boards
// adjacent stations saw together, chained around the ring, with the loop-closure error reported.
//
// Pairwise extrinsics come by three methods, each chained around the ring on its own so that
// they can be compared: (a) the thesis's board plane and centre, (b) 3D corner correspondences,
// both from the corners lifted through the depth image, and (c) PnP of the RGB corners (stereo
// with fixed intrinsics). The result is (c) refined jointly over every observation with Ceres
// (network.h); the report says which steps ran.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/calib/board_depth.h"
#include "server/calib/board_views.h"
#include "server/calib/intrinsics.h"
#include "server/calib/network.h"

namespace hair::calib {

struct RigCalibrationOptions {
  BoardSpec board;
  IntrinsicsOptions intrinsics;
  // The IR->RGB and RGB->DSLR stereo of each station and the pairwise PnP between stations: pairs
  // whose corners disagree are dropped (the report lists them) instead of failing the set.
  StereoOptions stereo;
  // A Kinect IR or RGB camera with too few usable board views for Zhang's method keeps its factory
  // intrinsics (RigObservations::factory_depth / factory_rgb) instead of failing the calibration; the
  // report marks it NOT CALIBRATED. A real Kinect's factory intrinsics are within about 1 %; a
  // rig calibrated from pair captures alone (no single-station intrinsic poses) needs this.
  bool factory_intrinsics_fallback = true;
  // Depth pixel (u, v) sees IR pixel (u + x, v + y): the Kinect v1's offset (§3.1.2), used
  // until it is estimated from depth edges.
  double ir_to_depth_offset_x_px = 5, ir_to_depth_offset_y_px = 4;
  // Refine the whole network with Ceres; off, the result is method (c) chained.
  bool refine = true;
  NetworkOptions network;
  // Hears each step's name as it starts; returning false cancels the calibration.
  std::function<bool(const std::string& step)> progress;
  Status Validate() const;
};

// What a person can act on: per camera and station pair, what was used, dropped and why, and how
// the calibration ended. termination: kConverged; kFailed when a station's IR or Kinect RGB camera,
// its IR-to-RGB extrinsic or a pair of the chain around the rig could not be calibrated (too few
// views), kNoConvergence when one of them or the network refinement did not converge; `message`
// names which.
struct RigCalibrationReport : StageSummary {
  RigCalibrationReport() { message = "CalibrateRig was not called."; }
  struct Camera {
    int station_id = 0;
    std::string camera;  // "ir", "kinect_rgb", "dslr"
    int views = 0, used = 0;
    double rms_px = 0;
    std::string note;  // why it was not calibrated, or what stands in
  };
  struct Pair {
    int from = 0, to = 0;
    int boards_seen_by_both = 0;
    double rms_px = 0;                 // (c): the stereo's reprojection RMS
    int pairs_dropped = 0;             // (c): boards dropped because the two stations' corners disagree (in `dropped`)
    int boards_lifted = 0;             // boards whose corners both depth images lifted, for (a) and (b)
    double correspondence_rms_mm = 0;  // (b): the rigid fit's residual
    int corners_dropped = 0;           // (b): outlier corners
    std::string note;
  };
  std::vector<Camera> cameras;
  std::vector<Pair> pairs;
  std::vector<ViewReport> dropped;  // every view, and every stereo pair whose corners disagree, not used, with the reason
  std::vector<std::string> steps;   // what ran, in order
  std::string BriefReport() const;
};

// What the calibration sessions showed, as plain data (server/pipeline loads it): per station
// and camera ("ir", "kinect_rgb", "dslr") one board view per session, named by the session so
// that views of one board placement pair up across cameras and stations.
struct RigObservations {
  std::map<int, std::map<std::string, std::vector<BoardView>>> views;
  // Per station, the DSLR's factory intrinsics (device.json), to stand in when it has no views.
  std::map<int, Intrinsics> factory_dslr;
  // Per station, the Kinect's factory depth and RGB intrinsics (device.json), to stand in where too
  // few boards were seen (the IR camera's are the depth camera's with the IR-to-depth offset undone).
  std::map<int, Intrinsics> factory_depth, factory_rgb;
  // Per station, by session name: the depth image around each board its IR camera saw.
  std::map<int, std::map<std::string, DepthPatch>> depth;
  std::vector<std::string> sessions;
};

struct RigCalibrationResult {
  // Valid when report.converged(). created_utc is left empty: the caller stamps it.
  RigCalibration rig;
  RigCalibrationReport report;
  // Each pairwise method chained around the ring without refinement: "plane" (a),
  // "correspondence" (b), "pnp" (c); a method that could not run for some pair is absent.
  std::map<std::string, RigCalibration> methods;
};

// Invalid options, no sessions, fewer than 2 stations or inconsistent views are an error; a
// calibration cancelled through `progress` is a Cancelled error. Everything else is the report's
// termination.
Result<RigCalibrationResult> CalibrateRig(const RigCalibrationOptions& options, const RigObservations& observations);

}  // namespace hair::calib
