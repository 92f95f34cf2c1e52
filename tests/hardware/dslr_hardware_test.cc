// Needs a camera: a DSLR on USB that gphoto2 can drive (set to JPEG), and/or a V4L2 device at
// /dev/video0. Each test skips, saying so, when its device is not there. Label `hardware`.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "node/devices/gphoto2_camera.h"
#include "node/devices/v4l2_camera.h"

namespace hair::node {
namespace {

// The still decodes, at the size its SOF gave, and carries the settings every source reports.
void ExpectUsableStill(const DslrStill& still) {
  ASSERT_FALSE(still.jpeg.empty());
  EXPECT_GT(still.width, 0);
  EXPECT_GT(still.height, 0);
  const cv::Mat image = cv::imdecode(cv::Mat(1, int(still.jpeg.size()), CV_8U, const_cast<uint8_t*>(still.jpeg.data())), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << "the still does not decode";
  EXPECT_EQ(image.cols, still.width);
  EXPECT_EQ(image.rows, still.height);
  for (const char* key : {"iso", "shutter", "aperture", "model"}) {
    ASSERT_TRUE(still.settings.count(key)) << "no '" << key << "' setting";
    EXPECT_FALSE(still.settings.at(key).empty()) << "empty '" << key << "' setting";
  }
}

TEST(DslrHardware, Gphoto2CameraTakesAStill) {
  auto cam = OpenGphoto2Camera("");
  // Only autodetect finding nothing skips; a camera that is found and then fails is a failure.
  if (!cam.ok() && cam.status().code() == StatusCode::kNotFound && cam.status().message().rfind("no camera attached", 0) == 0)
    GTEST_SKIP() << cam.status().message();
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  auto still = (*cam)->Capture();
  ASSERT_TRUE(still.ok()) << (*cam)->Describe() << ": " << still.status().ToString();
  ExpectUsableStill(*still);
  for (const auto& [k, v] : still->settings) std::cout << (*cam)->Describe() << " " << k << " = " << v << "\n";
}

TEST(DslrHardware, V4l2DeviceTakesAStill) {
  const V4l2Options options;
  if (!std::filesystem::exists(options.device)) GTEST_SKIP() << "no camera attached: " << options.device << " does not exist";
  auto cam = OpenV4l2Camera(options);
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  auto still = (*cam)->Capture();
  ASSERT_TRUE(still.ok()) << (*cam)->Describe() << ": " << still.status().ToString();
  ExpectUsableStill(*still);
  EXPECT_FALSE(still->settings.at("format").empty());
  EXPECT_FALSE(still->settings.at("driver").empty());
  // A second capture works too: buffers went back to the driver.
  auto again = (*cam)->Capture();
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  ExpectUsableStill(*again);
}

}  // namespace
}  // namespace hair::node
