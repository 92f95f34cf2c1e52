// Joint ICP on real scans: the Stanford bunny's two scans as a two-station rig, and a real Kinect
// v1 depth frame dealt out to a three-station ring whose stations were moved.
#include <gtest/gtest.h>

#include <random>

#include "common/core/units.h"
#include "server/export/point_cloud_file.h"
#include "server/fusion/joint_icp.h"
#include "tests/support/split_scan.h"
#include "tests/support/test_data.h"

namespace hair::fusion {
namespace {

// Priors loose enough to leave the answer to the scans.
JointIcpOptions LooseJoint() {
  JointIcpOptions o;
  o.prior_rotation_deg = 45, o.prior_translation_m = 1;
  return o;
}

TEST(JointIcpRealData, TheBunnysTwoScansFromTheIdentityLandOnTheGroundTruth) {
  const auto p0 = testing::TestDataFile("bunny/bun0.pcd"), p4 = testing::TestDataFile("bunny/bun4.pcd");
  if (p0.empty() || p4.empty()) GTEST_SKIP() << "shared data not found: set HAIR_TEST_DATA to the folder holding bunny/bun0.pcd";
  auto bun0 = ReadPointCloudFile(p0);
  auto bun4 = ReadPointCloudFile(p4);
  ASSERT_TRUE(bun0.ok() && bun4.ok());
  // Station 0 is bun4's frame (fixed), station 1 bun0's, started at the identity: 34 deg off.
  JointIcpOptions o = LooseJoint();
  o.icp.source_voxel_m = 0;                // 397 and 361 points: every one
  o.icp.max_correspondence_m = 0.01;       // the scans are ~3.5 mm apart point to point
  const std::vector<PointCloud> clouds{WithNormals(*bun4, 10), *bun0};
  auto r = AlignJointly(o, clouds, {{0, 1}}, {RigidTransform(), RigidTransform()}, {RigidTransform(), RigidTransform()});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  const PoseError e = ComparePoses(r->rig_from_station[1], testing::BunnyTruth());
  std::cout << r->summary.BriefReport() << "; error against the ground truth " << e.rotation_deg << " deg, " << e.translation_m * 1e3 << " mm\n";
  // As pairwise ICP's test asks (PCL's point-to-point ICP stops about 6 degrees short).
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation_m, 0.002);
}

TEST(JointIcpRealData, AKinectFrameDealtToThreeMovedStationsComesHome) {
  const std::string rel = "kinect_frames/frame_20121214T142255.814212_depth.tiff";
  const auto tiff = testing::TestDataFile(rel);
  if (tiff.empty()) GTEST_SKIP() << testing::TestDataMissing(rel);
  auto frame = testing::LoadKinectDepthFrame(tiff.string());
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  const PointCloud room = ThinCloud(*frame, 0.01);
  // Each point goes to one of three stations at random; all three share the camera's frame as
  // the truth, and stations 1 and 2 start 1 deg and 1 cm off it.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> deal(0, 2);
  std::vector<PointCloud> clouds(3);
  for (const auto& p : room.points) clouds[size_t(deal(rng))].points.push_back(p);
  for (auto& c : clouds) c = WithNormals(c, 10);
  const std::vector<RigidTransform> truth(3);
  std::vector<RigidTransform> start = truth;
  start[1] = RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(1.0), Eigen::Vector3d(1, 2, 0).normalized())), {0.007, -0.005, 0.005});
  start[2] = RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(1.0), Eigen::Vector3d(0, 1, 1).normalized())), {-0.006, 0.006, 0.005});
  JointIcpOptions o = LooseJoint();
  o.icp.max_correspondence_m = 0.01;  // 1 cm voxels: the nearest partner is up to a voxel away
  auto r = AlignJointly(o, clouds, {{0, 1}, {1, 2}, {2, 0}}, start, start);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  for (size_t i = 1; i < 3; ++i) {
    const PoseError e = ComparePoses(r->rig_from_station[i], truth[i]);
    std::cout << "station " << i << ": " << e.rotation_deg << " deg, " << e.translation_m * 1e3 << " mm from the truth\n";
    // The bound of the pairwise split-scan test (global_registration_realdata_test).
    EXPECT_LT(e.rotation_deg, 0.3) << i;
    EXPECT_LT(e.translation_m, 0.003) << i;
  }
}

}  // namespace
}  // namespace hair::fusion
