// Joint refinement of the whole sensor network with Ceres (thesis §3.3, beyond it): every
// station's pose in the rig, its IR-to-RGB and RGB-to-DSLR extrinsics and every board
// placement's pose, and every camera's intrinsics, over the reprojection error of every corner in every IR, Kinect RGB and
// DSLR image that saw it, plus the distance of the depth readings on each board to its plane,
// under a robust loss. One station stays fixed as the rig frame.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/calib/board_views.h"

namespace hair::calib {

enum class NetworkCamera { kIr = 0, kRgb = 1, kDslr = 2 };
const char* NetworkCameraName(NetworkCamera c);

struct NetworkProblem {
  BoardSpec board;
  // Initial values. stations[fixed_station] keeps its pose.
  std::vector<StationCalibration> stations;
  size_t fixed_station = 0;
  struct Corners {
    size_t station = 0;
    NetworkCamera camera = NetworkCamera::kRgb;
    std::string board;                     // the placement, by name
    std::vector<Eigen::Vector2d> corners;  // ObjectPoints() order
  };
  struct Surface {
    size_t station = 0;
    std::string board;
    std::vector<Eigen::Vector3d> readings;  // depth readings on the board: depth pixel u, v and z, metres
  };
  std::vector<Corners> corners;
  std::vector<Surface> surfaces;
};

struct NetworkOptions {
  // Huber scale of the reprojection residuals, pixels, and the depth residuals' sigma, metres.
  double pixel_loss_px = 1.0;
  double depth_sigma_m = 0.002;
  bool use_depth = true;
  bool refine_station_extrinsics = true;  // rgb_from_depth and dslr_from_rgb too, not only the poses
  bool refine_intrinsics = true;          // every camera's fx, fy, cx, cy, k1, k2, p1, p2
  bool refine_k3 = false;
  // The IR-to-depth offset from the depth readings on tilted boards, starting at each station's.
  bool estimate_ir_offset = true;
  int max_iterations = 200;
  int threads = 2;
  Status Validate() const;
};

// termination: Ceres' own, kConverged, kNoConvergence (out of iterations) or kFailed.
struct NetworkSummary : StageSummary {
  NetworkSummary() { message = "RefineNetwork was not called."; }
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
  std::string ceres_report;  // Ceres' brief report
  std::string BriefReport() const;
};

struct NetworkResult {
  // The refined network; the initial values where the refinement did not converge.
  std::vector<StationCalibration> stations;
  std::map<std::string, RigidTransform> rig_from_board;
  // Per station and camera ("station_2_dslr"), the final reprojection RMS, pixels; per station
  // the depth-to-plane RMS, millimetres ("station_2_depth_plane").
  std::map<std::string, double> rms;
  std::map<std::string, int> observations;
  // Per station and camera ("station_2_dslr") and board, that view's final reprojection RMS, pixels.
  std::map<std::string, std::map<std::string, double>> view_rms;
  NetworkSummary summary;
};

// Boards are placed from the first station whose Kinect RGB (else IR) saw them, by PnP. A
// problem in which a station or a board has no observation is an error that says so; a problem
// that does not converge is a summary termination.
Result<NetworkResult> RefineNetwork(const NetworkOptions& options, const NetworkProblem& problem);

}  // namespace hair::calib
