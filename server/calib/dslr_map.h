// The thesis's DSLR registration (§2.3.2): a piecewise-linear map from Kinect RGB pixels to DSLR
// pixels, built from one board's corners seen by both cameras: a Delaunay triangulation of the
// RGB corners and an affine map per triangle, the nearest triangle's map outside the board.
// Being a map between images, it is exact only on the board's plane; the projective model (the
// DSLR's intrinsics and its extrinsic to the station) holds everywhere, and eval compares them.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"

namespace hair::calib {

class PiecewiseLinearMap {
 public:
  // Matching points: rgb[i] and dslr[i] are one corner. At least 3, not all on a line.
  static Result<PiecewiseLinearMap> Build(const std::vector<Eigen::Vector2d>& rgb, const std::vector<Eigen::Vector2d>& dslr);
  Eigen::Vector2d Map(const Eigen::Vector2d& rgb_pixel) const;
  size_t triangles() const { return affine_.size(); }

 private:
  struct Triangle {
    Eigen::Vector2d a, b, c;             // RGB vertices
    Eigen::Matrix<double, 2, 3> affine;  // dslr = affine * (u, v, 1)
  };
  std::vector<Triangle> affine_;
};

// The projective model: a point in the station's depth frame to its DSLR pixel, through
// rgb_from_depth, dslr_from_rgb and the DSLR's intrinsics with distortion.
std::optional<Eigen::Vector2d> ProjectToDslr(const StationCalibration& station, const Eigen::Vector3d& p_depth);

}  // namespace hair::calib
