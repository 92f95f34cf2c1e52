// Registration from an unknown start on real scans: the Stanford bunny (bun0 onto bun4) from the
// identity and from a quarter turn, and a real Kinect v1 frame split into two random halves with
// one moved by 30 degrees and 20 cm.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <iostream>

#include "server/export/point_cloud_file.h"
#include "server/fusion/global_registration.h"
#include "tests/support/split_scan.h"
#include "tests/support/test_data.h"

namespace hair::fusion {
namespace {

// What hair-fuse align does: every source point in the ICP, normals from 10 neighbours.
GlobalRegistrationOptions AlignDefaults() {
  GlobalRegistrationOptions o;
  o.icp.source_voxel_m = 0;
  return o;
}

struct Bunny {
  PointCloud bun0, bun4;
};

Bunny LoadBunny() {
  Bunny b;
  auto p0 = ReadPointCloudFile(testing::TestDataFile("bunny/bun0.pcd"));
  auto p4 = ReadPointCloudFile(testing::TestDataFile("bunny/bun4.pcd"));
  EXPECT_TRUE(p0.ok() && p4.ok());
  if (!p0.ok() || !p4.ok()) return b;
  p0->normals.clear(), p4->normals.clear();
  b.bun0 = WithNormals(*p0, 10), b.bun4 = WithNormals(*p4, 10);
  return b;
}

PoseError RegisterAndCompare(const GlobalRegistrationOptions& o, const PointCloud& source, const PointCloud& target, const RigidTransform& truth) {
  auto r = RegisterGlobally(o, source, target);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return {180, 1e3};
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  const PoseError e = ComparePoses(r->target_from_source, truth);
  const PoseError coarse = ComparePoses(r->coarse_target_from_source, truth);
  std::cout << r->summary.BriefReport() << "\n  coarse pose " << coarse.rotation_deg << " deg, " << coarse.translation_m * 1e3
            << " mm from the truth; refined " << e.rotation_deg << " deg, " << e.translation_m * 1e3 << " mm\n";
  return e;
}

TEST(GlobalRegistration, BunnyFromTheIdentity) {
  if (testing::TestDataFile("bunny/bun0.pcd").empty()) GTEST_SKIP() << testing::TestDataMissing("bunny/bun0.pcd");
  const Bunny b = LoadBunny();
  const PoseError e = RegisterAndCompare(AlignDefaults(), b.bun0, b.bun4, testing::BunnyTruth());
  EXPECT_LT(e.rotation_deg, 2.0);  // PCL's own ICP test stops about 6 degrees short
  EXPECT_LT(e.translation_m, 0.003);
}

TEST(GlobalRegistration, BunnyFromAQuarterTurnAboutY) {
  if (testing::TestDataFile("bunny/bun0.pcd").empty()) GTEST_SKIP() << testing::TestDataMissing("bunny/bun0.pcd");
  const Bunny b = LoadBunny();
  // The source turned 90 degrees about +Y: the truth is the bunny's composed with the turn undone.
  const RigidTransform turn(Eigen::Matrix3d(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY())), Eigen::Vector3d::Zero());
  PointCloud turned = b.bun0;
  for (size_t i = 0; i < turned.size(); ++i) {
    turned.points[i] = (turn * turned.points[i].cast<double>()).cast<float>();
    turned.normals[i] = (turn.R() * turned.normals[i].cast<double>()).cast<float>();
  }
  const PoseError e = RegisterAndCompare(AlignDefaults(), turned, b.bun4, testing::BunnyTruth() * turn.Inverse());
  EXPECT_LT(e.rotation_deg, 2.0);
  EXPECT_LT(e.translation_m, 0.003);
}

TEST(GlobalRegistration, KinectFrameSplitAndMovedBy30DegreesAnd20Cm) {
  const std::string rel = "kinect_frames/frame_20121214T142255.814212_depth.tiff";
  const auto tiff = testing::TestDataFile(rel);
  if (tiff.empty()) GTEST_SKIP() << testing::TestDataMissing(rel);
  auto frame = testing::LoadKinectDepthFrame(tiff.string());
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  ASSERT_GT(frame->size(), 200000u);
  // Thinned to 1 cm first so the test takes seconds, not the minutes of 300k points.
  const PointCloud room = ThinCloud(*frame, 0.01);
  for (uint64_t seed : {1, 2, 3}) {  // 3 is the hardest of seeds 1-8 (1.1 mm)
    testing::SplitScan split = testing::SplitAndMove(room, 30, 0.2, seed);
    split.target = WithNormals(split.target, 10);
    std::cout << "seed " << seed << ": " << split.source.size() << " -> " << split.target.size() << " points\n";
    const PoseError e = RegisterAndCompare(AlignDefaults(), split.source, split.target, split.truth);
    EXPECT_LT(e.rotation_deg, 0.3) << "seed " << seed;
    EXPECT_LT(e.translation_m, 0.003) << "seed " << seed;
  }
}

}  // namespace
}  // namespace hair::fusion
