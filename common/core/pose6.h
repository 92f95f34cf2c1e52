// A pose as Ceres' parameter blocks hold it: angle-axis (radians), then translation. The one
// conversion calib's network refinement and fusion's pose graph share.
#pragma once

#include <array>

#include "common/core/rigid_transform.h"

namespace hair {

using Pose6 = std::array<double, 6>;
Pose6 ToPose6(const RigidTransform& t);
RigidTransform FromPose6(const Pose6& p);

}  // namespace hair
