// JPEG marker parsing and Huffman-table insertion (node/devices/jpeg_info) against libjpeg's own
// output through OpenCV.
#include "node/devices/jpeg_info.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/unit/node/devices/test_jpeg.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;
using namespace test_jpeg;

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

}  // namespace
}  // namespace hair::node
