#include "common/core/rigid_transform.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

TEST(RigidTransform, ComposesRightToLeftAndInverts) {
  RigidTransform a_from_b(Eigen::Matrix3d(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(1, 0, 0));
  RigidTransform b_from_c(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 2, 0));
  Eigen::Vector3d p_c(0, 0, 0);
  Eigen::Vector3d p_a = (a_from_b * b_from_c) * p_c;
  // (0,2,0) rotated 90 deg about z is (-2,0,0); plus (1,0,0).
  EXPECT_NEAR(p_a.x(), -1, 1e-12);
  EXPECT_NEAR(p_a.y(), 0, 1e-12);
  Eigen::Vector3d back = a_from_b.Inverse() * (a_from_b * Eigen::Vector3d(0.3, -0.2, 5));
  EXPECT_NEAR((back - Eigen::Vector3d(0.3, -0.2, 5)).norm(), 0, 1e-12);
  EXPECT_NEAR(a_from_b.RotationAngleDeg(), 90, 1e-9);
}

TEST(RigidTransform, ComparePosesReportsAngleAndDistance) {
  RigidTransform a;
  RigidTransform b(Eigen::Matrix3d(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.003, 0, 0.004));
  PoseError e = ComparePoses(a, b);
  EXPECT_NEAR(e.rotation_deg, 0.5, 1e-9);
  EXPECT_NEAR(e.translation_m, 0.005, 1e-12);
  Eigen::Matrix4d m = b.Matrix();
  EXPECT_NEAR(ComparePoses(RigidTransform::FromMatrix(m), b).rotation_deg, 0, 1e-6);
}

}  // namespace
}  // namespace hair
