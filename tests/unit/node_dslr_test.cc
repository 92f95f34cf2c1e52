// DSLR sources without a camera: JPEG marker parsing and Huffman-table insertion against
// libjpeg's own output, V4L2 format choice and YUYV conversion against hand-computed pixels, the
// gphoto2 helpers, and the gphoto2 download path through libgphoto2's real "directory" driver.
#include <gphoto2/gphoto2-port-result.h>
#include <gphoto2/gphoto2-result.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "node/devices/gphoto2_camera.h"
#include "node/devices/jpeg_info.h"
#include "node/devices/v4l2_camera.h"
#include "tests/support/test_data.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;

using Bytes = std::vector<uint8_t>;

// A colour image with gradients and seeded noise, so every Huffman table is exercised.
cv::Mat TestImage(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      cv::Vec3b& p = image.at<cv::Vec3b>(v, u);
      p[0] = uint8_t((p[0] / 4) + u * 191 / width);
      p[1] = uint8_t((p[1] / 4) + v * 191 / height);
    }
  return image;
}

Bytes Encode(const cv::Mat& image, const std::vector<int>& params = {cv::IMWRITE_JPEG_QUALITY, 90}) {
  Bytes out;
  EXPECT_TRUE(cv::imencode(".jpg", image, out, params));
  return out;
}

cv::Mat Decode(const Bytes& jpeg) { return cv::imdecode(cv::Mat(1, int(jpeg.size()), CV_8U, const_cast<uint8_t*>(jpeg.data())), cv::IMREAD_COLOR); }

struct Segment {
  uint8_t marker;
  size_t offset, length;  // offset of the 0xFF; length counts the marker's two bytes too
};

// Marker segments of a well-formed JPEG up to and including the first SOS.
std::vector<Segment> SegmentsUpToScan(const Bytes& j) {
  std::vector<Segment> out;
  for (size_t pos = 2; pos + 4 <= j.size();) {
    const size_t len = size_t(j[pos + 2]) << 8 | j[pos + 3];
    out.push_back({j[pos + 1], pos, len + 2});
    if (j[pos + 1] == 0xDA) break;
    pos += len + 2;
  }
  return out;
}

Bytes StripHuffmanTables(const Bytes& j) {
  Bytes out(j.begin(), j.begin() + 2);
  size_t end = 2;
  for (const auto& s : SegmentsUpToScan(j)) {
    if (s.marker != 0xC4) out.insert(out.end(), j.begin() + std::ptrdiff_t(s.offset), j.begin() + std::ptrdiff_t(s.offset + s.length));
    end = s.offset + s.length;
  }
  out.insert(out.end(), j.begin() + std::ptrdiff_t(end), j.end());
  return out;
}

// Every Huffman table before the first scan, keyed by its class/id byte: 16 counts, then symbols.
std::map<uint8_t, Bytes> HuffmanTables(const Bytes& j) {
  std::map<uint8_t, Bytes> tables;
  for (const auto& s : SegmentsUpToScan(j)) {
    if (s.marker != 0xC4) continue;
    for (size_t p = s.offset + 4; p < s.offset + s.length;) {
      const uint8_t id = j[p];
      size_t symbols = 0;
      for (int i = 1; i <= 16; ++i) symbols += j[p + size_t(i)];
      tables[id] = Bytes(j.begin() + std::ptrdiff_t(p + 1), j.begin() + std::ptrdiff_t(p + 17 + symbols));
      p += 17 + symbols;
    }
  }
  return tables;
}

void WriteFile(const std::filesystem::path& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

// ---------------------------------------------------------------- JPEG markers

TEST(JpegInfo, ReadsTheFrameHeaderOfAnOpenCvJpeg) {
  const Bytes j = Encode(TestImage(37, 23));
  auto info = ReadJpegInfo(j);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->width, 37);
  EXPECT_EQ(info->height, 23);
  EXPECT_EQ(info->components, 3);
  EXPECT_EQ(info->precision_bits, 8);
  EXPECT_EQ(info->sof_marker, 0xC0);
  EXPECT_TRUE(info->has_huffman_tables);
  EXPECT_TRUE(info->has_end_marker);
  ASSERT_LT(info->first_scan_offset + 1, j.size());
  EXPECT_EQ(j[info->first_scan_offset], 0xFF);
  EXPECT_EQ(j[info->first_scan_offset + 1], 0xDA);
}

TEST(JpegInfo, ReadsSizesAbove255AndGreyAndProgressiveFrames) {
  // The DSLR's full frame: both dimensions need the high byte of the 16-bit fields.
  auto big = ReadJpegInfo(Encode(cv::Mat(3168, 4752, CV_8UC3, cv::Scalar(40, 80, 120))));
  ASSERT_TRUE(big.ok()) << big.status().ToString();
  EXPECT_EQ(big->width, 4752);
  EXPECT_EQ(big->height, 3168);

  cv::Mat grey(50, 70, CV_8UC1, cv::Scalar(128));
  auto g = ReadJpegInfo(Encode(grey));
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->components, 1);
  EXPECT_EQ(g->width, 70);

  auto p = ReadJpegInfo(Encode(TestImage(64, 40), {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->sof_marker, 0xC2);
  EXPECT_EQ(p->width, 64);
  EXPECT_EQ(p->height, 40);
}

TEST(JpegInfo, RejectsWhatIsNotAJpegAndSaysWhatItIs) {
  auto empty = ReadJpegInfo({});
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(empty.status().message(), HasSubstr("no bytes"));

  Bytes png;
  ASSERT_TRUE(cv::imencode(".png", TestImage(8, 8), png));
  auto p = ReadJpegInfo(png);
  EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(p.status().message(), HasSubstr("not a JPEG"));
  EXPECT_THAT(p.status().message(), HasSubstr("0x89 0x50"));
  EXPECT_THAT(p.status().message(), HasSubstr("PNG"));

  const Bytes raw = {'I', 'I', 42, 0, 8, 0, 0, 0, 0x43, 0x52};  // how a Canon CR2 starts
  EXPECT_THAT(ReadJpegInfo(raw).status().message(), HasSubstr("set the camera to JPEG"));

  const Bytes one = {0xFF};
  EXPECT_EQ(ReadJpegInfo(one).status().code(), StatusCode::kInvalidArgument);
}

TEST(JpegInfo, EveryCutBeforeTheScanIsReportedAsTruncated) {
  const Bytes j = Encode(TestImage(32, 32));
  auto full = ReadJpegInfo(j);
  ASSERT_TRUE(full.ok());
  const size_t header_end = full->first_scan_offset + 4;  // the SOS marker and its length
  for (size_t n = 2; n < header_end; ++n) {
    auto r = ReadJpegInfo(std::span<const uint8_t>(j.data(), n));
    ASSERT_FALSE(r.ok()) << "cut at " << n;
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << "cut at " << n;
    EXPECT_THAT(r.status().message(), HasSubstr("truncated")) << "cut at " << n << ": " << r.status().message();
  }
  // A cut inside the first DQT names the segment and where it starts.
  const auto segments = SegmentsUpToScan(j);
  const auto dqt = std::find_if(segments.begin(), segments.end(), [](const Segment& s) { return s.marker == 0xDB; });
  ASSERT_NE(dqt, segments.end());
  auto r = ReadJpegInfo(std::span<const uint8_t>(j.data(), dqt->offset + 10));
  EXPECT_THAT(r.status().message(), HasSubstr("DQT segment at offset " + std::to_string(dqt->offset)));
}

TEST(JpegInfo, ACutInsideTheImageDataLosesTheEndMarker) {
  const Bytes j = Encode(TestImage(64, 64));
  auto cut = ReadJpegInfo(std::span<const uint8_t>(j.data(), j.size() / 2 + 20));
  ASSERT_TRUE(cut.ok()) << cut.status().ToString();
  EXPECT_FALSE(cut->has_end_marker);
  Bytes padded = j;  // V4L2 buffers often carry zeros after EOI
  padded.resize(j.size() + 100, 0);
  auto p = ReadJpegInfo(padded);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(p->has_end_marker);
}

TEST(JpegInfo, CorruptMarkersAreNamed) {
  Bytes j = Encode(TestImage(16, 16));
  Bytes bad = j;
  bad[2] = 0x12;  // where the first marker's 0xFF should be
  EXPECT_THAT(ReadJpegInfo(bad).status().message(), HasSubstr("expected a marker at offset 2, found 0x12"));
  const Bytes short_length = {0xFF, 0xD8, 0xFF, 0xDB, 0x00, 0x01, 0x00};
  EXPECT_THAT(ReadJpegInfo(short_length).status().message(), HasSubstr("DQT at offset 2 has length 1"));
  const Bytes scan_first = {0xFF, 0xD8, 0xFF, 0xDA, 0x00, 0x02, 0xFF, 0xD9};
  EXPECT_THAT(ReadJpegInfo(scan_first).status().message(), HasSubstr("before any frame header (SOF)"));
  const Bytes eoi_first = {0xFF, 0xD8, 0xFF, 0xD9};
  EXPECT_THAT(ReadJpegInfo(eoi_first).status().message(), HasSubstr("EOI at offset 2 before any scan"));
}

// ---------------------------------------------------------------- Huffman tables

TEST(DefaultHuffmanTables, AreTheTablesLibjpegWritesByDefault) {
  // libjpeg without optimize_coding writes the T.81 K.3 tables: ours must match byte for byte.
  const Bytes original = Encode(TestImage(48, 32));
  const auto theirs = HuffmanTables(original);
  ASSERT_EQ(theirs.size(), 4u);  // DC and AC, luminance and chrominance
  const Bytes stripped = StripHuffmanTables(original);
  auto info = ReadJpegInfo(stripped);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  const Bytes fixed = InsertDefaultHuffmanTables(stripped, *info);
  EXPECT_EQ(HuffmanTables(fixed), theirs);
}

TEST(DefaultHuffmanTables, MakeATablelessFrameDecodeToTheSamePixels) {
  const Bytes original = Encode(TestImage(96, 64));
  const Bytes stripped = StripHuffmanTables(original);
  ASSERT_LT(stripped.size(), original.size());
  auto info = ReadJpegInfo(stripped);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_FALSE(info->has_huffman_tables);
  const Bytes fixed = InsertDefaultHuffmanTables(stripped, *info);
  // One DHT segment: marker, length, and 4 tables of (1 + 16 + symbols) bytes, 12 + 162 + 12 + 162 symbols.
  EXPECT_EQ(fixed.size(), stripped.size() + 4 + 4 * 17 + 12 + 162 + 12 + 162);
  auto fixed_info = ReadJpegInfo(fixed);
  ASSERT_TRUE(fixed_info.ok()) << fixed_info.status().ToString();
  EXPECT_TRUE(fixed_info->has_huffman_tables);
  EXPECT_EQ(fixed_info->width, 96);
  const cv::Mat a = Decode(original), b = Decode(fixed);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  // Same coefficients through the same decoder: exactly the same pixels.
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
}

TEST(DefaultHuffmanTables, LeaveAFrameWithTablesAlone) {
  const Bytes j = Encode(TestImage(16, 16));
  auto info = ReadJpegInfo(j);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(InsertDefaultHuffmanTables(j, *info), j);
}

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

// ---------------------------------------------------------------- gphoto2 helpers

TEST(Gphoto2Choice, NoCameraIsNotFound) {
  auto c = ChooseGphoto2Camera({}, "");
  EXPECT_EQ(c.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(c.status().message(), HasSubstr("no camera attached"));
}

TEST(Gphoto2Choice, TheFirstCameraOrTheOneOnThePort) {
  const std::vector<Gphoto2Detected> d = {{"USB PTP Class Camera", "usb:001,004"}, {"Canon EOS 500D", "usb:001,004"}, {"Nikon DSC D90", "usb:002,007"}};
  auto first = ChooseGphoto2Camera(d, "");
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->model, "Canon EOS 500D");  // the named driver, not the generic one, on the same port
  EXPECT_EQ(first->port, "usb:001,004");
  auto nikon = ChooseGphoto2Camera(d, "usb:002,007");
  ASSERT_TRUE(nikon.ok());
  EXPECT_EQ(nikon->model, "Nikon DSC D90");
  auto missing = ChooseGphoto2Camera(d, "usb:003,001");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("'usb:003,001'"));
  EXPECT_THAT(missing.status().message(), HasSubstr("Nikon DSC D90 at usb:002,007"));
}

TEST(Gphoto2Choice, ADiskPortGetsTheDirectoryDriver) {
  auto disk = ChooseGphoto2Camera({}, "disk:/media/card");
  ASSERT_TRUE(disk.ok()) << disk.status().ToString();
  EXPECT_EQ(disk->model, "Directory Browse");
  EXPECT_EQ(disk->port, "disk:/media/card");
  EXPECT_EQ(ChooseGphoto2Camera({}, "disk:").status().code(), StatusCode::kInvalidArgument);
}

TEST(Gphoto2Widgets, TheFirstNameTheCameraHasIsUsed) {
  EXPECT_EQ(Gphoto2WidgetNames("shutter"), (std::vector<std::string>{"shutterspeed", "shutterspeed2", "exposuretime"}));
  EXPECT_TRUE(Gphoto2WidgetNames("focus").empty());
  const std::vector<std::string> nikon = {"iso", "shutterspeed2", "f-number", "serialnumber"};
  EXPECT_EQ(ChooseGphoto2Widget("shutter", nikon), "shutterspeed2");
  EXPECT_EQ(ChooseGphoto2Widget("aperture", nikon), "f-number");
  EXPECT_EQ(ChooseGphoto2Widget("serial", nikon), "serialnumber");
  const std::vector<std::string> canon = {"iso", "shutterspeed", "shutterspeed2", "aperture"};
  EXPECT_EQ(ChooseGphoto2Widget("shutter", canon), "shutterspeed");
  EXPECT_EQ(ChooseGphoto2Widget("aperture", canon), "aperture");
  EXPECT_EQ(ChooseGphoto2Widget("serial", canon), "");
}

TEST(Gphoto2Settings, NormalizeToOneSpelling) {
  EXPECT_EQ(NormalizeAperture("f/8"), "f/8");
  EXPECT_EQ(NormalizeAperture("8"), "f/8");
  EXPECT_EQ(NormalizeAperture(" F8.0 "), "f/8");
  EXPECT_EQ(NormalizeAperture("f5.6"), "f/5.6");
  EXPECT_EQ(NormalizeAperture("implicit auto"), "implicit auto");
  EXPECT_EQ(NormalizeShutter("1/125"), "1/125");
  EXPECT_EQ(NormalizeShutter("1/125s"), "1/125");
  EXPECT_EQ(NormalizeShutter("0.008"), "1/125");
  EXPECT_EQ(NormalizeShutter("0.0080s"), "1/125");
  EXPECT_EQ(NormalizeShutter("1/4000"), "1/4000");
  EXPECT_EQ(NormalizeShutter("30"), "30");
  EXPECT_EQ(NormalizeShutter("30\""), "30");
  EXPECT_EQ(NormalizeShutter("2.5"), "2.5");
  EXPECT_EQ(NormalizeShutter("0.3"), "0.3");  // not a whole reciprocal
  EXPECT_EQ(NormalizeShutter("bulb"), "bulb");
  EXPECT_EQ(NormalizeIso("100"), "100");
  EXPECT_EQ(NormalizeIso("ISO 1600"), "1600");
  EXPECT_EQ(NormalizeIso("Auto"), "auto");
  EXPECT_EQ(NormalizeIso("Auto ISO"), "auto");
  EXPECT_EQ(NormalizeIso("Hi 1"), "Hi 1");
}

TEST(Gphoto2Errors, NameTheCallTheCameraAndGphotosText) {
  Status claim = Gphoto2Error("gp_camera_init", GP_ERROR_IO_USB_CLAIM, "Canon EOS 500D at usb:001,004");
  EXPECT_EQ(claim.code(), StatusCode::kUnavailable);
  EXPECT_THAT(claim.message(), HasSubstr("gp_camera_init on Canon EOS 500D at usb:001,004 failed: "));
  EXPECT_THAT(claim.message(), HasSubstr(gp_port_result_as_string(GP_ERROR_IO_USB_CLAIM)));
  EXPECT_THAT(claim.message(), HasSubstr("(gphoto2 error -53)"));
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR_CAMERA_BUSY).code(), StatusCode::kUnavailable);
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR_NOT_SUPPORTED).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(Gphoto2Error("gp_abilities_list_lookup_model", GP_ERROR_MODEL_NOT_FOUND).code(), StatusCode::kNotFound);
  EXPECT_EQ(Gphoto2Error("gp_camera_file_get", GP_ERROR_CORRUPTED_DATA).code(), StatusCode::kDataLoss);
  EXPECT_EQ(Gphoto2Error("gp_port_info_list_lookup_path", GP_ERROR_UNKNOWN_PORT).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR).code(), StatusCode::kIoError);
  EXPECT_EQ(Gphoto2Error("gp_camera_autodetect", GP_ERROR).message().rfind("gp_camera_autodetect failed: ", 0), 0u);
}

// ---------------------------------------------------------------- gphoto2 through the directory driver
// libgphoto2's "Directory Browse" driver serves a folder as a camera card, so the open, list,
// download, delete and settings paths run through the real library here. It cannot capture.

TEST(Gphoto2Directory, DownloadsTheFileUntouchedAndDeletesItWhenAsked) {
  testing::ScopedTempDir dir("hair-gphoto2");
  const Bytes jpeg = Encode(TestImage(640, 480));
  WriteFile(dir.path() / "still.jpg", jpeg);
  auto cam = Gphoto2Camera::Open("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  EXPECT_EQ((*cam)->model(), "Directory Browse");
  EXPECT_EQ((*cam)->Describe(), "gphoto2 Directory Browse at disk:" + dir.path().string());
  auto files = (*cam)->ListFiles("/");
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_EQ(*files, std::vector<std::string>{"still.jpg"});

  auto kept = (*cam)->Download("/", "still.jpg", /*delete_from_camera=*/false);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->jpeg, jpeg);
  EXPECT_EQ(kept->width, 640);
  EXPECT_EQ(kept->height, 480);
  EXPECT_EQ(kept->settings.at("model"), "Directory Browse");
  // The driver has no config widgets, so the exposure is unknown rather than invented.
  EXPECT_EQ(kept->settings.at("iso"), "unknown");
  EXPECT_EQ(kept->settings.at("shutter"), "unknown");
  EXPECT_EQ(kept->settings.at("aperture"), "unknown");
  EXPECT_EQ(kept->settings.count("serial"), 0u);
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "still.jpg"));

  auto taken = (*cam)->Download("/", "still.jpg", /*delete_from_camera=*/true);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  EXPECT_EQ(taken->jpeg, jpeg);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "still.jpg"));
}

TEST(Gphoto2Directory, CaptureIsUnsupportedAndSaysSo) {
  testing::ScopedTempDir dir("hair-gphoto2");
  auto cam = OpenGphoto2Camera("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  auto still = (*cam)->Capture();
  ASSERT_FALSE(still.ok());
  EXPECT_EQ(still.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(still.status().message(), HasSubstr("gp_camera_capture on Directory Browse at disk:" + dir.path().string() + " failed: "));
  EXPECT_THAT(still.status().message(), HasSubstr(gp_port_result_as_string(GP_ERROR_NOT_SUPPORTED)));
}

TEST(Gphoto2Directory, NonJpegAndMissingFilesAreNamed) {
  testing::ScopedTempDir dir("hair-gphoto2");
  Bytes png;
  ASSERT_TRUE(cv::imencode(".png", TestImage(8, 8), png));
  WriteFile(dir.path() / "IMG_0001.png", png);
  const Bytes jpeg = Encode(TestImage(64, 64));
  WriteFile(dir.path() / "cut.jpg", Bytes(jpeg.begin(), jpeg.begin() + std::ptrdiff_t(jpeg.size() / 2)));
  auto cam = Gphoto2Camera::Open("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();

  auto png_still = (*cam)->Download("/", "IMG_0001.png", false);
  EXPECT_EQ(png_still.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(png_still.status().message(), HasSubstr("'/IMG_0001.png' of Directory Browse"));
  EXPECT_THAT(png_still.status().message(), HasSubstr("not a JPEG"));

  auto cut = (*cam)->Download("/", "cut.jpg", false);
  EXPECT_EQ(cut.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(cut.status().message(), HasSubstr("without an EOI marker"));

  auto missing = (*cam)->Download("/", "nope.jpg", false);
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("gp_camera_file_get on '/nope.jpg' of Directory Browse"));
}

TEST(Gphoto2Directory, AMissingFolderIsNotFound) {
  testing::ScopedTempDir dir("hair-gphoto2");
  const std::string port = "disk:" + (dir.path() / "no-such-card").string();
  auto cam = OpenGphoto2Camera(port);
  EXPECT_EQ(cam.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("gphoto2 port '" + port + "': no such folder"));
}

TEST(Gphoto2Camera, APortWithNoCameraIsNotFound) {
  // No machine has USB bus 999, so this holds with or without a camera attached.
  auto cam = OpenGphoto2Camera("usb:999,999");
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("no camera at gphoto2 port 'usb:999,999'"));
}

}  // namespace
}  // namespace hair::node
