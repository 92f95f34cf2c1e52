#include "common/core/rigid_transform.h"

#include <gtest/gtest.h>

#include "common/core/pose6.h"
#include "common/core/units.h"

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

namespace hair {
namespace {

TEST(Units, DegreesAndRadiansRoundTrip) {
  EXPECT_DOUBLE_EQ(DegToRad(180), M_PI);
  EXPECT_DOUBLE_EQ(RadToDeg(M_PI / 2), 90);
  EXPECT_NEAR(RadToDeg(DegToRad(37.5)), 37.5, 1e-12);
}

TEST(Pose6, IsAngleAxisThenTranslationAndRoundTrips) {
  const RigidTransform t(Eigen::Matrix3d(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, -1).normalized())), Eigen::Vector3d(0.1, -0.2, 1.5));
  const Pose6 p = ToPose6(t);
  EXPECT_NEAR(Eigen::Vector3d(p[0], p[1], p[2]).norm(), 0.3, 1e-12);
  EXPECT_NEAR(Eigen::Vector3d(p[0], p[1], p[2]).normalized().dot(Eigen::Vector3d(1, 2, -1).normalized()), 1.0, 1e-12);
  EXPECT_EQ(p[5], 1.5);
  const PoseError e = ComparePoses(FromPose6(p), t);
  EXPECT_LT(e.rotation_deg, 1e-9);
  EXPECT_LT(e.translation_m, 1e-12);
  const RigidTransform identity = FromPose6(Pose6{0, 0, 0, 1, 2, 3});
  EXPECT_EQ(identity.translation, Eigen::Vector3d(1, 2, 3));
  EXPECT_LT(identity.RotationAngleDeg(), 1e-12);
}

}  // namespace
}  // namespace hair
