// The rig calibration as plain data (DESIGN §5): per station its cameras' intrinsics, the
// extrinsics between them and its pose in the rig. Reading and writing it is common/io's.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/types.h"

namespace hair {

// One station. Its frame is the depth camera's (OpenCV axes).
struct StationCalibration {
  int station_id = 0;
  Intrinsics depth;  // the depth image's intrinsics (the IR camera's, moved by the IR-to-depth offset)
  Intrinsics ir;     // the IR camera's
  Intrinsics rgb;
  Intrinsics dslr;
  // Depth pixel (u, v) sees what IR pixel (u + offset.x, v + offset.y) sees (§3.1.2: 5 px, 4 px).
  Eigen::Vector2d ir_to_depth_offset_px = Eigen::Vector2d::Zero();
  RigidTransform rgb_from_depth;
  RigidTransform dslr_from_rgb;
  RigidTransform rig_from_station;
};

struct RigCalibration {
  std::vector<StationCalibration> stations;
  // Named residuals, e.g. "rgb_reprojection_rms_px", "dslr_reprojection_rms_px".
  std::map<std::string, double> residuals;
  double loop_closure_rotation_deg = 0;
  double loop_closure_translation_mm = 0;
  std::vector<std::string> sessions;
  std::string source;  // "hair-calibrate 0.1.0", "simulator truth", ...
  std::string created_utc;

  const StationCalibration* Station(int id) const;
};

}  // namespace hair
