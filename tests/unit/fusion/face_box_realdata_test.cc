// The face box on real Kinect v1 frames (PCL's grabber test sequence): a floor, a laptop and a
// box, and no one. OpenCV's frontal face cascade fires on the carpet in some of them; the face
// box must not take that for a face.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/geometry/depth.h"
#include "server/fusion/background.h"
#include "server/pipeline/fuse_session.h"
#include "tests/support/test_data.h"

namespace hair::fusion {
namespace {

TEST(FaceBoxRealData, NoFaceInKinectFramesWithoutAPersonThoughTheCascadeFires) {
  const char* frames[] = {"frame_20121214T142255.814212", "frame_20121214T142256.068683", "frame_20121214T142256.332395"};
  auto cascade = pipeline::ReadFaceCascade(pipeline::kDefaultFaceCascade);
  if (!cascade.ok()) GTEST_SKIP() << cascade.status().ToString();
  // kinect_frames/intrinsics.xml: one camera model for depth and colour (the frames are registered).
  StationCalibration cal;
  for (Intrinsics* k : {&cal.depth, &cal.rgb}) {
    k->width = 640, k->height = 480;
    k->fx = k->fy = 525, k->cx = 320, k->cy = 240;
  }
  int detections = 0;
  for (const char* f : frames) {
    const auto depth_path = testing::TestDataFile(std::string("kinect_frames/") + f + "_depth.tiff");
    const auto rgb_path = testing::TestDataFile(std::string("kinect_frames/") + f + "_rgb.tiff");
    if (depth_path.empty() || rgb_path.empty()) GTEST_SKIP() << "shared data not found: set HAIR_TEST_DATA to the folder holding kinect_frames/";
    cv::Mat d = cv::imread(depth_path.string(), cv::IMREAD_UNCHANGED), bgr = cv::imread(rgb_path.string(), cv::IMREAD_COLOR);
    ASSERT_EQ(d.type(), CV_16UC1) << f;
    ASSERT_EQ(bgr.cols, 640) << f;
    DepthImage depth(d.cols, d.rows, 1e-3);
    for (int v = 0; v < d.rows; ++v)
      for (int u = 0; u < d.cols; ++u) depth.at(u, v) = d.at<uint16_t>(v, u);
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    ColorImage colour;
    colour.width = rgb.cols, colour.height = rgb.rows;
    colour.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
    const OrganizedPoints points = DepthToPoints(cal.depth, depth);
    auto box = FindFaceBox({}, *cascade, colour, points, cal);
    ASSERT_TRUE(box.ok()) << box.status().ToString();
    // Either rule alone turns the carpet down: with the size rule off, the relief rule does.
    FaceBoxOptions relief_only;
    relief_only.min_face_width_m = 0.01;
    auto flat = FindFaceBox(relief_only, *cascade, colour, points, cal);
    ASSERT_TRUE(flat.ok()) << flat.status().ToString();
    EXPECT_FALSE(flat->found) << f << ": relief " << flat->relief_m * 1e3 << " mm";
    if (flat->detections > 0) {
      EXPECT_NE(flat->message.find("is flat"), std::string::npos) << flat->message;
    }
    std::cout << f << " (size rule off): " << flat->message << "\n";
    EXPECT_FALSE(box->found) << f << ": took the detection at (" << box->x << ", " << box->y << ") " << box->width << " px, " << box->width_m
                             << " m wide, relief " << box->relief_m * 1e3 << " mm";
    EXPECT_FALSE(box->message.empty()) << f;
    detections += box->detections;
    std::cout << f << ": " << box->detections << " detections; " << box->message << "\n";
  }
  // The check is not idle: the cascade fired on these frames.
  EXPECT_GT(detections, 0);
}

}  // namespace
}  // namespace hair::fusion
