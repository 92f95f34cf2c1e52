// Back-projection of a real Kinect v1 frame against the organised cloud PCL built from it.
#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/geometry/depth.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

TEST(KinectFrames, BackProjectionMatchesThePclCloudOnEveryValidPixel) {
  auto tiff = testing::TestDataFile("kinect_frames/frame_20121214T142255.814212_depth.tiff");
  auto pcd = testing::TestDataFile("kinect_frames/frame_20121214T142255.814212.pcd");
  if (tiff.empty() || pcd.empty())
    GTEST_SKIP() << testing::TestDataMissing(tiff.empty() ? "kinect_frames/frame_20121214T142255.814212_depth.tiff"
                                                          : "kinect_frames/frame_20121214T142255.814212.pcd");
  cv::Mat d = cv::imread(tiff.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(d.type(), CV_16UC1);
  ASSERT_EQ(d.cols, 640);
  ASSERT_EQ(d.rows, 480);
  DepthImage depth(d.cols, d.rows, 1e-3);
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) depth.at(u, v) = d.at<uint16_t>(v, u);
  // kinect_frames/intrinsics.xml: fx = fy = 525, cx = 320, cy = 240, z = d * 0.001.
  Intrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 525;
  k.cx = 320;
  k.cy = 240;
  OrganizedPoints ours = DepthToPoints(k, depth);

  pcl::PointCloud<pcl::PointXYZRGBA> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(pcd.string(), cloud), 0);
  ASSERT_EQ(cloud.width, 640u);
  ASSERT_EQ(cloud.height, 480u);
  size_t valid = 0, mismatched_validity = 0;
  double worst = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const auto& p = cloud.at(u, v);
      size_t i = size_t(v) * 640 + u;
      bool pcl_valid = std::isfinite(p.z);
      if (pcl_valid != bool(ours.valid[i])) {
        ++mismatched_validity;
        continue;
      }
      if (!pcl_valid) continue;
      ++valid;
      worst = std::max({worst, double(std::abs(p.x - ours.points[i].x())), double(std::abs(p.y - ours.points[i].y())),
                        double(std::abs(p.z - ours.points[i].z()))});
    }
  EXPECT_EQ(mismatched_validity, 0u);
  EXPECT_GT(valid, 200000u);  // the frame is mostly valid
  EXPECT_LT(worst, 1e-6) << "worst coordinate difference " << worst << " m over " << valid << " pixels";
  RecordProperty("valid_pixels", std::to_string(valid));
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", worst);
  RecordProperty("worst_difference_m", buf);
}

}  // namespace
}  // namespace hair
