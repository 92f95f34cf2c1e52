#include "common/sim/rig.h"

#include <cmath>

#include "common/sim/sim_session.h"

#include <gtest/gtest.h>

namespace hair::sim {
namespace {

TEST(Rig, DefaultsAreValid) { EXPECT_TRUE(RigOptions{}.Validate().ok()); }

TEST(Rig, WithoutJitterFourStationsOnA1200mmCircleNinetyDegreesApartFacingTheHead) {
  RigOptions o;
  o.radius_jitter_m = o.height_jitter_m = o.angle_jitter_deg = 0;
  auto rig = MakeRig(o);
  ASSERT_TRUE(rig.ok());
  ASSERT_EQ(rig->truth.stations.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const auto& nominal = rig->factory[i].rig_from_station;
    const auto& truth = rig->truth.stations[i].rig_from_station;
    Eigen::Vector3d c = nominal.translation;
    EXPECT_NEAR(std::hypot(c.x(), c.z()), 1.2, 1e-12);
    EXPECT_NEAR(c.y(), 0.05, 1e-12);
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

// The jitter changes where stations stand, not the draws of the perturbations and intrinsics.
TEST(Rig, JitterMovesTheStationsButNotTheirPerturbations) {
  RigOptions flat;
  flat.radius_jitter_m = flat.height_jitter_m = flat.angle_jitter_deg = 0;
  auto a = MakeRig(flat), b = MakeRig(RigOptions{});
  ASSERT_TRUE(a.ok() && b.ok());
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a->truth.stations[i].ir.fx, b->truth.stations[i].ir.fx);
    EXPECT_EQ(a->truth.stations[i].dslr.cx, b->truth.stations[i].dslr.cx);
    const PoseError pa = ComparePoses(a->factory[i].rig_from_station, a->truth.stations[i].rig_from_station);
    const PoseError pb = ComparePoses(b->factory[i].rig_from_station, b->truth.stations[i].rig_from_station);
    EXPECT_NEAR(pa.rotation_deg, pb.rotation_deg, 1e-9);
  }
}

// Rigs of different seeds differ in their set-up geometry, within the jitter, and every station
// still looks at the head: the head's sphere lies in each depth camera's view, near its centre;
// every adjacent pair can still share a calibration board.
TEST(Rig, EachSeedIsItsOwnGeometryAndEveryStationSeesTheHead) {
  const RigOptions def;
  std::vector<std::vector<Eigen::Vector3d>> positions;
  for (uint64_t seed : {uint64_t(20261213), uint64_t(1), uint64_t(2), uint64_t(3), uint64_t(4), uint64_t(5), uint64_t(6), uint64_t(7)}) {
    RigOptions o;
    o.seed = seed;
    auto rig = MakeRig(o);
    ASSERT_TRUE(rig.ok()) << seed;
    std::vector<Eigen::Vector3d> pos;
    for (size_t i = 0; i < 4; ++i) {
      const Eigen::Vector3d c = rig->factory[i].rig_from_station.translation;
      EXPECT_LE(std::abs(std::hypot(c.x(), c.z()) - def.radius_m), def.radius_jitter_m + 1e-12) << seed;
      EXPECT_LE(std::abs(c.y() - def.height_m), def.height_jitter_m + 1e-12) << seed;
      const double angle = std::atan2(c.x(), c.z()) * 180 / M_PI;
      EXPECT_LE(std::abs(std::remainder(angle - 90.0 * double(i), 360.0)), i == 0 ? 1e-9 : def.angle_jitter_deg + 1e-9) << seed;
      if (i > 0) {
        const Eigen::Vector3d p = pos[i - 1];
        const double gap = std::remainder(angle - std::atan2(p.x(), p.z()) * 180 / M_PI, 360.0);
        EXPECT_LE(std::abs(gap - 90.0), def.angle_jitter_deg + 1e-9) << seed;
      }
      EXPECT_GT(rig->factory[i].rig_from_station.R().col(2).dot(-c.normalized()), 0.9999) << seed;
      pos.push_back(c);
      // The head (a 10 cm sphere at the origin) projects inside the true depth camera's image.
      const auto& s = rig->truth.stations[i];
      const Eigen::Vector3d h = DepthFromRig(s) * Eigen::Vector3d::Zero();
      ASSERT_GT(h.z(), 0.5) << seed;
      const double u = s.depth.fx * h.x() / h.z() + s.depth.cx, v = s.depth.fy * h.y() / h.z() + s.depth.cy;
      const double r_px = s.depth.fx * 0.1 / h.z();
      EXPECT_GT(u - r_px, 0) << seed << " station " << i + 1;
      EXPECT_LT(u + r_px, s.depth.width) << seed << " station " << i + 1;
      EXPECT_GT(v - r_px, 0) << seed << " station " << i + 1;
      EXPECT_LT(v + r_px, s.depth.height) << seed << " station " << i + 1;
    }
    positions.push_back(pos);
    // The rig seeds deploy/measure-calibration-fusion.sh calibrates (planning a board takes a while).
    if (seed > 3) continue;
    CalibrationPlanOptions po;
    po.poses_per_pair = 2;
    po.poses_per_station = 0;
    auto plan = PlanCalibrationBoards(*rig, po);
    ASSERT_TRUE(plan.ok()) << "seed " << seed << ": " << plan.status().message();
    EXPECT_EQ(plan->size(), 4u * 2u);
  }
  for (size_t a = 0; a < positions.size(); ++a)
    for (size_t b = a + 1; b < positions.size(); ++b) {
      double far = 0;
      for (size_t i = 1; i < 4; ++i) far = std::max(far, (positions[a][i] - positions[b][i]).norm());
      EXPECT_GT(far, 0.02) << "rigs " << a << " and " << b << " share one geometry";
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
  // 12 cm above the RGB camera, which is pitched down to the head centre: 0.12 cos(pitch).
  const Eigen::Vector3d c = s.rig_from_station.translation;
  EXPECT_NEAR(rig_from_dslr.translation.y() - c.y(), 0.12 * std::cos(std::atan2(c.y(), std::hypot(c.x(), c.z()))), 1e-6);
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
  o = {};
  o.angle_jitter_deg = 45;
  EXPECT_FALSE(MakeRig(o).ok());
  o = {};
  o.radius_m = 0.55;
  EXPECT_FALSE(MakeRig(o).ok());
}

}  // namespace
}  // namespace hair::sim
