// DSLR registration against the truth, off the board's plane (calibration issue, item 7): the
// thesis's piecewise-linear RGB-to-DSLR map and the projective model, both asked where true head
// and hair points land in the DSLR image.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"

namespace hair::eval {

struct DslrMappingOptions {
  // The projective model sees each point as the Kinect would measure it: its true depth pixel,
  // the depth along the ray perturbed by sigma = this x z^2 (metres), deprojected through the
  // estimated depth intrinsics. 0 measures the model alone.
  double depth_noise_per_m2 = 1.4e-3;
  uint64_t seed = 1;
  Status Validate() const;
};

struct DslrErrorStats {
  int points = 0;
  double median_px = 0, rms_px = 0, p95_px = 0;
};

struct DslrMappingError {
  int station_id = 0;
  std::string points;  // "head", "hair"
  DslrErrorStats piecewise_linear, projective;
};

// Per station: `piecewise_linear[id]` maps a Kinect RGB pixel to a DSLR pixel. Point sets are in
// the truth's rig frame, metres; each station scores the points that project into both its true
// RGB and DSLR images.
Result<std::vector<DslrMappingError>> EvaluateDslrMapping(
    const DslrMappingOptions& options, const RigCalibration& estimate, const RigCalibration& truth,
    const std::map<int, std::function<Eigen::Vector2d(const Eigen::Vector2d&)>>& piecewise_linear,
    const std::map<std::string, std::vector<Eigen::Vector3d>>& point_sets);

}  // namespace hair::eval
