#include "common/sim/rig.h"

#include <gtest/gtest.h>

namespace hair::sim {
namespace {

TEST(Rig, DefaultsAreValid) { EXPECT_TRUE(RigOptions{}.Validate().ok()); }

TEST(Rig, FourStationsOnA1200mmCircleNinetyDegreesApartFacingTheHead) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  ASSERT_EQ(rig->truth.stations.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const auto& nominal = rig->factory[i].rig_from_station;
    const auto& truth = rig->truth.stations[i].rig_from_station;
    Eigen::Vector3d c = nominal.translation;
    EXPECT_NEAR(std::hypot(c.x(), c.z()), 1.2, 1e-12);
    double angle = std::atan2(c.x(), c.z()) * 180 / M_PI;
    EXPECT_NEAR(std::remainder(angle - 90.0 * i, 360.0), 0, 1e-9);
    // The optical axis points at the head centre.
    Eigen::Vector3d axis = nominal.R().col(2);
    EXPECT_GT(axis.dot(-c.normalized()), 0.9999);
    // The true pose is perturbed by a few degrees and centimetres, not more.
    PoseError e = ComparePoses(nominal, truth);
    EXPECT_GT(e.rotation_deg + e.translation_m, 0.0);
    EXPECT_LT(e.rotation_deg, 10.0);
    EXPECT_LT(e.translation_m, 0.1);
    EXPECT_EQ(rig->truth.stations[i].ir_to_depth_offset_px, Eigen::Vector2d(5, 4));
    EXPECT_EQ(rig->truth.stations[i].dslr.width, 4752);
  }
}

TEST(Rig, SameSeedSameRigOtherSeedOtherRig) {
  RigOptions a, b;
  b.seed = a.seed + 1;
  auto r1 = MakeRig(a), r2 = MakeRig(a), r3 = MakeRig(b);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r1->truth.stations[i].rig_from_station.translation, r2->truth.stations[i].rig_from_station.translation);
    EXPECT_NE(r1->truth.stations[i].rig_from_station.translation, r3->truth.stations[i].rig_from_station.translation);
  }
}

TEST(Rig, DslrLooksAtTheHeadFromAboveTheKinect) {
  auto rig = MakeRig({});
  const auto& s = rig->factory[0];
  RigidTransform rig_from_dslr = DslrFromRig(s).Inverse();
  // 12 cm above the RGB camera, which is pitched down 2.4 degrees to the head centre: 0.12 cos(2.4 deg).
  EXPECT_NEAR(rig_from_dslr.translation.y() - s.rig_from_station.translation.y(), 0.12 * std::cos(std::atan2(0.05, 1.2)), 1e-6);
  Eigen::Vector3d head_in_dslr = DslrFromRig(s) * Eigen::Vector3d::Zero();
  EXPECT_NEAR(head_in_dslr.y() / head_in_dslr.z(), 0, 0.01);
}

TEST(Rig, BadOptionsAreRefused) {
  RigOptions o;
  o.num_stations = 0;
  EXPECT_FALSE(MakeRig(o).ok());
  o = {};
  o.radius_m = 9;
  EXPECT_FALSE(MakeRig(o).ok());
}

}  // namespace
}  // namespace hair::sim
