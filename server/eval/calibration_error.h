// Calibration against the truth (DESIGN §7): per-station pose errors, intrinsics errors, residuals.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"

namespace hair::eval {

struct CalibrationErrorOptions {
  // Station whose pose fixes the common frame (calibration fixes one station as the rig frame).
  int reference_station = 1;
  Status Validate() const;
};

struct StationCalibrationError {
  int station_id = 0;
  double rotation_deg = 0;  // rig_from_station, after aligning the reference station
  double translation_mm = 0;
  double rgb_from_depth_rotation_deg = 0, rgb_from_depth_translation_mm = 0;
  double dslr_from_rgb_rotation_deg = 0, dslr_from_rgb_translation_mm = 0;
  double depth_focal_error_px = 0, rgb_focal_error_px = 0, dslr_focal_error_px = 0;
  double depth_principal_error_px = 0, rgb_principal_error_px = 0, dslr_principal_error_px = 0;
  double ir_offset_error_px = 0;
};

struct CalibrationErrorSummary : StageSummary {
  std::vector<StationCalibrationError> stations;
  double max_rotation_deg = 0, max_translation_mm = 0;
  std::vector<int> missing_stations;  // in the truth, not in the estimate
  // Copied from the estimate: its own residuals and loop-closure error.
  std::map<std::string, double> residuals;
  double loop_closure_rotation_deg = 0, loop_closure_translation_mm = 0;
  std::string BriefReport() const;
};

Result<CalibrationErrorSummary> CompareCalibration(const CalibrationErrorOptions& options, const RigCalibration& estimate,
                                                   const RigCalibration& truth);

}  // namespace hair::eval
