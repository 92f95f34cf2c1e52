// Registration from an unknown start on real scans: the Stanford bunny (bun0 onto bun4) from the
// identity and from a quarter turn, and a real Kinect v1 frame split into two random halves with
// one moved by 30 degrees and 20 cm.
#include <gtest/gtest.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>

#include "server/export/point_cloud_file.h"
#include "server/fusion/global_registration.h"
#include "server/fusion/pcl_convert.h"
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

// The coarse step's normals and FPFH come from one shared radius search per point and each pair's
// features computed once; they must be what PCL's own estimators give on the same thinned cloud
// (the normals up to rounding, the FPFH on the same normals).
TEST(GlobalRegistration, FeaturesAreThoseOfPclsNormalAndFpfhEstimation) {
  if (testing::TestDataFile("bunny/bun0.pcd").empty()) GTEST_SKIP() << testing::TestDataMissing("bunny/bun0.pcd");
  const Bunny b = LoadBunny();
  const double voxel = 0.006, normal_r = 2 * voxel, feature_r = 5 * voxel;
  const RegistrationFeatures ours = DescribeForRegistration(b.bun0, voxel, normal_r, feature_r);

  PointCloud thin = ThinCloud(b.bun0, voxel);
  thin.normals.clear();
  const auto thin_pcl = ToPcl(thin);
  pcl::NormalEstimation<pcl::PointXYZRGBNormal, pcl::Normal> ne;
  ne.setInputCloud(thin_pcl);
  ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZRGBNormal>>());
  ne.setRadiusSearch(normal_r);
  ne.setViewPoint(0, 0, 0);
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  auto kept = pcl::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
  for (size_t i = 0; i < thin_pcl->size(); ++i) {
    if (!normals[i].getNormalVector3fMap().allFinite()) continue;
    auto p = (*thin_pcl)[i];
    p.getNormalVector3fMap() = normals[i].getNormalVector3fMap();
    kept->push_back(p);
  }
  // PCL's FPFH on our normals: theirs differ in rounding (a covariance summed in another order),
  // and a pair's angle near a bin's edge can then fall in the next bin.
  const auto ours_pcl = ToPcl(ours.cloud);
  pcl::FPFHEstimation<pcl::PointXYZRGBNormal, pcl::PointXYZRGBNormal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(ours_pcl);
  fpfh.setInputNormals(ours_pcl);
  fpfh.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZRGBNormal>>());
  fpfh.setRadiusSearch(feature_r);
  pcl::PointCloud<pcl::FPFHSignature33> features;
  fpfh.compute(features);

  ASSERT_GT(kept->size(), 300u);
  ASSERT_EQ(ours.cloud.size(), kept->size());
  ASSERT_EQ(ours.fpfh.size(), features.size());
  double worst_normal_deg = 0, worst_bin = 0;
  size_t moved = 0;
  for (size_t i = 0; i < kept->size(); ++i) {
    if ((ours.cloud.points[i] - (*kept)[i].getVector3fMap()).norm() > 1e-6f) ++moved;
    const double c = std::clamp(double(ours.cloud.normals[i].dot((*kept)[i].getNormalVector3fMap())), -1.0, 1.0);
    worst_normal_deg = std::max(worst_normal_deg, std::acos(c) * 180 / M_PI);
    for (int k = 0; k < 33; ++k) worst_bin = std::max(worst_bin, double(std::abs(ours.fpfh[i][size_t(k)] - features[i].histogram[k])));
  }
  EXPECT_EQ(moved, 0u) << "points kept in another order than PCL's";
  EXPECT_LT(worst_normal_deg, 0.1);
  // Each of the three sub-histograms sums to 100; only the order of the float sums differs.
  EXPECT_LT(worst_bin, 1e-3);
  std::cout << kept->size() << " points: normals within " << worst_normal_deg << " deg of PCL's, FPFH bins within " << worst_bin << "\n";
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
