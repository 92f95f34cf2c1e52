// Registration on real scans: the Stanford bunny's bun0 onto bun4 (PCL's test data), from the identity.
#include <gtest/gtest.h>

#include "server/export/point_cloud_file.h"
#include "server/fusion/icp.h"
#include "tests/support/test_data.h"

namespace hair::fusion {
namespace {

// The ground truth that maps bun0 into bun4's frame (a rotation of -34.4 deg about +Y).
RigidTransform BunnyTruth() {
  Eigen::Matrix4d m;
  m << 0.825336, 0, -0.564642, 0.037267, 0, 1, 0, 0, 0.564642, 0, 0.825336, 0.038325, 0, 0, 0, 1;
  return RigidTransform::FromMatrix(m);
}

// What hair-fuse align does by default: every source point, normals from the files.
IcpOptions AlignDefaults() {
  IcpOptions o;
  o.source_voxel_m = 0;
  return o;
}

TEST(BunnyRegistration, Bun0OntoBun4FromTheIdentityLandsOnTheGroundTruth) {
  const auto p0 = testing::TestDataFile("bunny/bun0.pcd"), p4 = testing::TestDataFile("bunny/bun4.pcd");
  if (p0.empty() || p4.empty()) GTEST_SKIP() << "shared data not found: set HAIR_TEST_DATA to the folder holding bunny/bun0.pcd";
  auto bun0 = ReadPointCloudFile(p0);
  auto bun4 = ReadPointCloudFile(p4);
  ASSERT_TRUE(bun0.ok()) << bun0.status().ToString();
  ASSERT_TRUE(bun4.ok()) << bun4.status().ToString();
  ASSERT_EQ(bun0->size(), 397u);
  ASSERT_EQ(bun4->size(), 361u);
  // bun0.pcd carries normals, bun4.pcd only x y z: hair-fuse align estimates them from 10 neighbours.
  ASSERT_EQ(bun0->normals.size(), 397u);
  ASSERT_TRUE(bun4->normals.empty());
  auto r = AlignPointToPlane(AlignDefaults(), *bun0, WithNormals(*bun4, 10), RigidTransform());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NE(r->summary.termination, Termination::kFailed) << r->summary.BriefReport();
  const PoseError e = ComparePoses(r->target_from_source, BunnyTruth());
  std::cout << r->summary.BriefReport() << "; error against the ground truth " << e.rotation_deg << " deg, " << e.translation_m * 1e3 << " mm\n";
  // The target; PCL's point-to-point ICP test stops about 6 degrees short.
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation_m, 0.002);
}

TEST(BunnyRegistration, EstimatedNormalsOnBothWorkToo) {
  const auto p0 = testing::TestDataFile("bunny/bun0.pcd"), p4 = testing::TestDataFile("bunny/bun4.pcd");
  if (p0.empty() || p4.empty()) GTEST_SKIP() << "shared data not found";
  auto bun0 = ReadPointCloudFile(p0);
  auto bun4 = ReadPointCloudFile(p4);
  ASSERT_TRUE(bun0.ok() && bun4.ok());
  PointCloud a = *bun0, b = *bun4;
  a.normals.clear(), b.normals.clear();
  auto r = AlignPointToPlane(AlignDefaults(), WithNormals(a, 10), WithNormals(b, 10), RigidTransform());
  ASSERT_TRUE(r.ok());
  const PoseError e = ComparePoses(r->target_from_source, BunnyTruth());
  std::cout << r->summary.BriefReport() << "; error " << e.rotation_deg << " deg, " << e.translation_m * 1e3 << " mm\n";
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation_m, 0.002);
}

}  // namespace
}  // namespace hair::fusion
