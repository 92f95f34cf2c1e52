#include "common/geometry/camera.h"

#include <gtest/gtest.h>

#include "common/geometry/depth.h"

namespace hair {
namespace {

Intrinsics Lens(bool distorted) {
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 525;
  k.fy = 526;
  k.cx = 319.5;
  k.cy = 239.5;
  if (distorted) k.distortion = {0.04, -0.09, 0.001, -0.0005, 0.01};
  return k;
}

TEST(Camera, ProjectThenDeprojectIsIdentity) {
  for (bool distorted : {false, true}) {
    Intrinsics k = Lens(distorted);
    for (double u : {5.0, 100.3, 319.5, 600.0, 634.9})
      for (double v : {3.0, 240.2, 470.0}) {
        Eigen::Vector3d p = Deproject(k, {u, v}, 1.37);
        EXPECT_NEAR(p.z(), 1.37, 1e-12);
        auto px = Project(k, p);
        ASSERT_TRUE(px.has_value());
        // Undistortion converges to far below a thousandth of a pixel on this lens.
        EXPECT_NEAR(px->x(), u, 1e-6) << "distorted=" << distorted;
        EXPECT_NEAR(px->y(), v, 1e-6);
      }
  }
}

TEST(Camera, PointsBehindTheCameraDoNotProject) { EXPECT_FALSE(Project(Lens(false), {0, 0, -1}).has_value()); }

TEST(Camera, DepthToColourRegistrationFollowsTheExtrinsic) {
  // (3.4)-(3.6): a colour camera 2.5 cm to the left sees a point 1 m ahead 13.125 px to the right.
  Intrinsics c = Lens(false);
  RigidTransform rgb_from_depth(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.025, 0, 0));
  auto px = DepthPointToColorPixel(c, rgb_from_depth, {0, 0, 1});
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(px->x(), 319.5 + 525 * 0.025, 1e-9);
  EXPECT_NEAR(px->y(), 239.5, 1e-9);
}

}  // namespace
}  // namespace hair
