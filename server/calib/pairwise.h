// Pairwise station extrinsics from one board seen by two stations, in 3D: the board's corners
// lifted into each station's depth frame (thesis §3.3). Two of the three methods of the
// calibration issue; the third, PnP from the RGB corners, is the stereo of intrinsics.h.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"

namespace hair::calib {

// The same board corners (same order, ObjectPoints() of a BoardSpec with `cols` per row) as 3D
// points in station A's and station B's frames, metres.
struct CornerPairs {
  std::vector<Eigen::Vector3d> in_a, in_b;
  int cols = 9;
};

// (a) The thesis's plane-normal-and-centre method (3.7)-(3.12), corrected: the rotation taking
// A's board normal to B's turns about their cross product (the thesis writes a dot product), and
// the rotation about the normal, which a normal and a centre leave free, is fixed by the board's
// in-plane row direction. Normals come from a least-squares plane through the corners.
Result<RigidTransform> BoardPlaneExtrinsic(const CornerPairs& pairs);

struct CorrespondenceOptions {
  // Corners whose residual exceeds max(min_outlier_m, this x the median residual) are dropped
  // and the fit is made again, until none is.
  double outlier_factor = 3.0;
  double min_outlier_m = 0.005;
  Status Validate() const;
};
struct CorrespondenceResult {
  RigidTransform b_from_a;
  double rms_m = 0;
  int used = 0, dropped = 0;
};

// (b) Every corner as a 3D correspondence: the least-squares rigid fit (Umeyama, through Eigen),
// with outlier corners (a depth hole, a flying pixel at the board's edge) rejected.
Result<CorrespondenceResult> CornerCorrespondenceExtrinsic(const CorrespondenceOptions& options, const CornerPairs& pairs);

}  // namespace hair::calib
