// V4L2 still cameras without a device (node/devices/v4l2_camera): format choice and YUYV
// conversion against hand-computed pixels, frame-to-still encoding, and the errors of devices that
// are missing or are not video devices.
#include "node/devices/v4l2_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "node/devices/jpeg_info.h"
#include "tests/unit/node/devices/test_jpeg.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;
using namespace test_jpeg;

// ---------------------------------------------------------------- V4L2

TEST(V4l2Options, DefaultsAreValid) { EXPECT_TRUE(V4l2Options{}.Validate().ok()) << V4l2Options{}.Validate().ToString(); }

TEST(V4l2Options, BadFieldsAreNamed) {
  V4l2Options o;
  o.jpeg_quality = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("jpeg_quality is 0"));
  o = {};
  o.buffers = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("buffers is 0"));
  o = {};
  o.fourccs = {FourCc('G', 'R', 'E', 'Y')};
  EXPECT_THAT(o.Validate().message(), HasSubstr("GREY"));
  o = {};
  o.width = 0;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
}

TEST(V4l2Format, FourCcNamesMatchTheKernel) {
  EXPECT_EQ(FourCcName(kFourCcMjpeg), "MJPG");
  EXPECT_EQ(FourCcName(kFourCcYuyv), "YUYV");
  EXPECT_EQ(kFourCcMjpeg, 0x47504A4Du);  // v4l2_fourcc('M', 'J', 'P', 'G') in videodev2.h
}

TEST(V4l2Format, MjpegIsPreferredAtTheSameSize) {
  const V4l2Options o;
  auto f = ChooseV4l2Format({{kFourCcYuyv, 1920, 1080}, {kFourCcMjpeg, 1920, 1080}}, o);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(*f, (V4l2FormatOption{kFourCcMjpeg, 1920, 1080}));
}

TEST(V4l2Format, YuyvIsTheFallback) {
  const V4l2Options o;
  const uint32_t grey = FourCc('G', 'R', 'E', 'Y');
  auto f = ChooseV4l2Format({{grey, 1920, 1080}, {kFourCcYuyv, 1920, 1080}, {kFourCcYuyv, 640, 480}}, o);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(*f, (V4l2FormatOption{kFourCcYuyv, 1920, 1080}));
}

TEST(V4l2Format, TheNearestSizeWinsAndOutranksTheFormat) {
  V4l2Options o;
  const std::vector<V4l2FormatOption> offered = {
      {kFourCcMjpeg, 640, 480}, {kFourCcMjpeg, 1280, 720}, {kFourCcMjpeg, 2592, 1944}, {kFourCcYuyv, 320, 240}};
  auto f = ChooseV4l2Format(offered, o);  // 1920x1080: |640| + |360| beats |672| + |864|
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(*f, (V4l2FormatOption{kFourCcMjpeg, 1280, 720}));
  o.width = 4000;
  o.height = 3000;
  EXPECT_EQ(*ChooseV4l2Format(offered, o), (V4l2FormatOption{kFourCcMjpeg, 2592, 1944}));
  o.width = 320;
  o.height = 240;
  EXPECT_EQ(*ChooseV4l2Format(offered, o), (V4l2FormatOption{kFourCcYuyv, 320, 240}));
  // Equally far: the larger frame.
  o.width = 1000;
  o.height = 600;
  EXPECT_EQ(*ChooseV4l2Format({{kFourCcMjpeg, 900, 500}, {kFourCcMjpeg, 1100, 700}}, o), (V4l2FormatOption{kFourCcMjpeg, 1100, 700}));
}

TEST(V4l2Format, NothingUsableIsAClearError) {
  V4l2Options o;
  o.device = "/dev/video7";
  auto none = ChooseV4l2Format({}, o);
  EXPECT_EQ(none.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(none.status().message(), HasSubstr("/dev/video7 offers no capture formats"));
  auto other = ChooseV4l2Format({{FourCc('G', 'R', 'E', 'Y'), 640, 480}, {FourCc('N', 'V', '1', '2'), 1280, 720}}, o);
  EXPECT_EQ(other.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(other.status().message(), HasSubstr("offers none of MJPG, YUYV; it offers GREY 640x480, NV12 1280x720"));
}

// Hand computation, BT.601 limited range (what COLOR_YUV2BGR_YUYV implements):
//   R = 1.164 (Y - 16) + 1.596 (V - 128)
//   G = 1.164 (Y - 16) - 0.813 (V - 128) - 0.391 (U - 128)
//   B = 1.164 (Y - 16) + 2.018 (U - 128)
// grey  Y=128 U=128 V=128: R = G = B = 1.164 * 112 = 130.4 -> 130
// red   Y=81  U=90  V=240: R = 75.7 + 178.8 = 254.4, G = 75.7 - 91.1 + 14.9 = -0.5, B = 75.7 - 76.7 = -1.0
// green Y=145 U=54  V=34:  R = 150.2 - 150.0 = 0.2, G = 150.2 + 76.4 + 28.9 = 255.5, B = 150.2 - 149.3 = 0.9
// OpenCV works in fixed point with slightly different rounding, so allow one level.
TEST(YuyvToBgr, MatchesHandComputedPixelsAndHonoursTheStride) {
  const int width = 4, height = 2, stride = 12;  // 8 bytes of pixels and 4 of padding per row
  Bytes yuyv(size_t(stride) * height, 0xEE);
  const uint8_t row0[] = {128, 128, 128, 128, 81, 90, 81, 240};
  const uint8_t row1[] = {145, 54, 145, 34, 128, 128, 128, 128};
  std::memcpy(&yuyv[0], row0, 8);
  std::memcpy(&yuyv[stride], row1, 8);
  auto bgr = YuyvToBgr(yuyv, width, height, stride);
  ASSERT_TRUE(bgr.ok()) << bgr.status().ToString();
  ASSERT_EQ(bgr->size(), size_t(width) * height * 3);
  auto expect_pixel = [&](int u, int v, int b, int g, int r) {
    const uint8_t* p = &(*bgr)[(size_t(v) * width + u) * 3];
    EXPECT_NEAR(p[0], b, 1) << "B at " << u << "," << v;
    EXPECT_NEAR(p[1], g, 1) << "G at " << u << "," << v;
    EXPECT_NEAR(p[2], r, 1) << "R at " << u << "," << v;
  };
  for (int u : {0, 1}) expect_pixel(u, 0, 130, 130, 130);
  for (int u : {2, 3}) expect_pixel(u, 0, 0, 0, 254);
  for (int u : {0, 1}) expect_pixel(u, 1, 1, 255, 0);
  for (int u : {2, 3}) expect_pixel(u, 1, 130, 130, 130);
}

TEST(YuyvToBgr, RejectsShortFramesAndOddWidths) {
  const Bytes yuyv(4 * 2 * 2 - 1, 128);
  auto short_frame = YuyvToBgr(yuyv, 4, 2, 0);
  EXPECT_EQ(short_frame.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(short_frame.status().message(), HasSubstr("15 bytes is short of the 16"));
  EXPECT_EQ(YuyvToBgr(Bytes(64, 128), 3, 2, 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(YuyvToBgr(Bytes(64, 128), 4, 2, 6).status().code(), StatusCode::kInvalidArgument);
}

TEST(StillFromV4l2Frame, EncodesYuyvAsAJpegOfTheFrameSize) {
  const int width = 64, height = 32;
  Bytes yuyv;
  for (int i = 0; i < width * height / 2; ++i) yuyv.insert(yuyv.end(), {81, 90, 81, 240});  // red, as above
  auto still = StillFromV4l2Frame(yuyv, {kFourCcYuyv, width, height}, 0, 95);
  ASSERT_TRUE(still.ok()) << still.status().ToString();
  EXPECT_EQ(still->width, width);
  EXPECT_EQ(still->height, height);
  const cv::Mat decoded = Decode(still->jpeg);
  ASSERT_EQ(decoded.cols, width);
  ASSERT_EQ(decoded.rows, height);
  const cv::Scalar mean = cv::mean(decoded);
  // A flat field at quality 95 comes back within a few levels (chroma is subsampled, not lost).
  EXPECT_NEAR(mean[0], 0, 3);
  EXPECT_NEAR(mean[1], 0, 3);
  EXPECT_NEAR(mean[2], 254, 3);
}

TEST(StillFromV4l2Frame, PassesMjpegThroughAndAddsMissingTables) {
  const Bytes original = Encode(TestImage(80, 48));
  const Bytes frame = StripHuffmanTables(original);
  auto still = StillFromV4l2Frame(frame, {kFourCcMjpeg, 80, 48}, 0, 95);
  ASSERT_TRUE(still.ok()) << still.status().ToString();
  EXPECT_EQ(still->width, 80);
  EXPECT_EQ(still->height, 48);
  EXPECT_TRUE(ReadJpegInfo(still->jpeg)->has_huffman_tables);
  EXPECT_EQ(cv::norm(Decode(original), Decode(still->jpeg), cv::NORM_INF), 0);
  auto untouched = StillFromV4l2Frame(original, {kFourCcMjpeg, 80, 48}, 0, 95);
  ASSERT_TRUE(untouched.ok());
  EXPECT_EQ(untouched->jpeg, original);
}

TEST(StillFromV4l2Frame, DamagedMjpegFramesAreErrors) {
  const Bytes original = Encode(TestImage(80, 48));
  auto cut = StillFromV4l2Frame(Bytes(original.begin(), original.begin() + std::ptrdiff_t(original.size() - 40)), {kFourCcMjpeg, 80, 48}, 0, 95);
  EXPECT_EQ(cut.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(cut.status().message(), HasSubstr("without an EOI marker"));
  auto junk = StillFromV4l2Frame(Bytes(100, 0), {kFourCcMjpeg, 80, 48}, 0, 95);
  EXPECT_THAT(junk.status().message(), HasSubstr("MJPG frame: not a JPEG"));
  EXPECT_EQ(StillFromV4l2Frame(Bytes(100, 0), {FourCc('N', 'V', '1', '2'), 8, 8}, 0, 95).status().code(), StatusCode::kInvalidArgument);
}

TEST(V4l2Camera, AMissingDeviceNamesThePath) {
  V4l2Options o;
  o.device = "/dev/video-hair-test-missing";
  auto cam = OpenV4l2Camera(o);
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("/dev/video-hair-test-missing: open failed: " + std::string(std::strerror(ENOENT))));
}

TEST(V4l2Camera, ANonVideoDeviceNamesTheIoctl) {
  ASSERT_TRUE(std::filesystem::exists("/dev/null"));
  V4l2Options o;
  o.device = "/dev/null";
  auto cam = OpenV4l2Camera(o);
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(cam.status().message(), HasSubstr("/dev/null: VIDIOC_QUERYCAP failed: " + std::string(std::strerror(ENOTTY))));
}

TEST(V4l2Camera, BadOptionsFailBeforeTheDeviceIsOpened) {
  V4l2Options o;
  o.device = "/dev/null";
  o.jpeg_quality = 101;
  auto cam = OpenV4l2Camera(o);
  EXPECT_EQ(cam.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(cam.status().message(), HasSubstr("jpeg_quality"));
}

}  // namespace
}  // namespace hair::node
