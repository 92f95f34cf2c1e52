#include "server/fusion/fuse.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "common/core/units.h"

namespace hair::fusion {
namespace {

TEST(FusionOptions, DefaultsAreValid) { EXPECT_TRUE(FusionOptions{}.Validate().ok()); }

TEST(FusionOptions, TheFaceBoxNeedsACascade) {
  FusionOptions o;
  o.background = BackgroundMethod::kFace;
  auto s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cascade"), std::string::npos);
  EXPECT_FALSE(ParseBackgroundMethod("walls").ok());
  EXPECT_EQ(*ParseBackgroundMethod("volume"), BackgroundMethod::kVolume);
}

TEST(FusionOptions, DriftAndDeterminedThresholdsAreChecked) {
  FusionOptions o;
  o.drift_warning_deg = 0;
  auto s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("drift_warning_deg"), std::string::npos) << s.message();
  o = {};
  o.drift_warning_m = -1;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.determined_min_eigen_ratio = 1.0;
  s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("determined_min_eigen_ratio"), std::string::npos) << s.message();
}

// The overlap test: better fitness by more than the tie wins whatever the RMSE; within the tie a
// lower RMSE wins only when the fitness is not lower (the calibrated rig seed 1 case: 0.2412 ->
// 0.2403 with a lower RMSE is turned down).
TEST(OverlapsBetter, OnlyAFitnessBetterByMoreThanTheTieIsKept) {
  EXPECT_TRUE(OverlapsBetter(0.1087, 0.2404));  // from a rig moved 1 deg / 1 cm
  EXPECT_TRUE(OverlapsBetter(0.24, 0.24 + 2 * kFitnessTie));
  EXPECT_FALSE(OverlapsBetter(0.24, 0.24 + 0.5 * kFitnessTie));
  EXPECT_FALSE(OverlapsBetter(0.2419, 0.2420));  // a demo's live rig: a tie, and farther from the truth
  EXPECT_FALSE(OverlapsBetter(0.2412, 0.2403));
  EXPECT_FALSE(OverlapsBetter(0.24, 0.24));
  EXPECT_FALSE(OverlapsBetter(0.3, 0.1));
}

// A move along the weakest direction (here a turn about the vertical axis through the points'
// centroid) is taken out; the rest of the move stays; a determined station keeps all of it.
TEST(DeterminedPart, TakesOutTheMoveAlongTheWeakestDirectionOnly) {
  StationObservability ob;
  ob.computed = true;
  ob.size_m = 0.1;
  ob.centroid_rig = Eigen::Vector3d(0.2, 0.0, 1.0);
  const double weakest[6] = {0, 1, 0, 0, 0, 0};  // [w * size_m, v]: a pure turn about +y
  std::copy(weakest, weakest + 6, ob.weakest_twist);
  const RigidTransform given(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.5, 0.1, 0.3));
  // The move: 1 degree about the vertical through the centroid, then 2 mm along x.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(DegToRad(1.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const RigidTransform about_centroid(turn, ob.centroid_rig - turn * ob.centroid_rig);
  const RigidTransform shift(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.002, 0, 0));
  const RigidTransform refined = shift * about_centroid * given;
  const RigidTransform kept = DeterminedPart(ob, given, refined) * given.Inverse();  // the move kept
  EXPECT_LT(kept.RotationAngleDeg(), 1e-6) << "the turn about the weak axis is taken out";
  const Eigen::Vector3d moved = kept * ob.centroid_rig - ob.centroid_rig;
  EXPECT_NEAR(moved.x(), 0.002, 1e-9) << "the shift stays";
  EXPECT_NEAR(moved.tail<2>().norm(), 0, 1e-9);
  ob.determined = true;
  const RigidTransform whole = DeterminedPart(ob, given, refined) * given.Inverse();
  EXPECT_NEAR(whole.RotationAngleDeg(), 1.0, 1e-6) << "a determined station keeps its whole move";
}

TEST(FuseStations, NamesAStationTheRigFileLacks) {
  RigCalibration rig;
  StationCalibration s1;
  s1.station_id = 1;
  s1.depth.width = 4, s1.depth.height = 3;
  rig.stations.push_back(s1);
  StationInput in;
  in.station_id = 2;
  in.depth = DepthImage(4, 3);
  auto r = FuseStations({}, rig, {in});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("station 2 is not in the rig file"), std::string::npos) << r.status().message();
  in.station_id = 1;
  in.depth = DepthImage(8, 6);
  r = FuseStations({}, rig, {in});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("depth is 8x6"), std::string::npos) << r.status().message();
}

TEST(VoxelDownsample, KeepsOnePointPerVoxelWithItsMeans) {
  PointCloud c;
  c.points = {{0.0001f, 0, 0}, {0.0009f, 0, 0}, {0.0105f, 0, 0}};
  c.colors = {{0, 0, 0}, {100, 100, 100}, {7, 7, 7}};
  c.normals = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const PointCloud d = VoxelDownsample(c, 0.002);
  ASSERT_EQ(d.size(), 2u);
  // The two points of the first voxel average, their normal too (renormalised).
  const size_t first = d.points[0].x() < 0.005f ? 0 : 1;
  EXPECT_NEAR(d.points[first].x(), 0.0005, 1e-6);
  EXPECT_EQ(d.colors[first][0], 50);
  EXPECT_NEAR(d.normals[first].norm(), 1.0, 1e-5);
}

}  // namespace
}  // namespace hair::fusion
