// Image encode and decode (common/codec/image_codec.h): lossless PNG depth and grey, colour in RGB
// order through PNG and JPEG, and the reduced decode the board search uses.
#include "common/codec/image_codec.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>

namespace hair {
namespace {

// A node encodes previews on its main thread while its still camera's thread encodes stills, the
// first encode made on the main thread after the other thread started. Both give whole JPEGs.
// (Under ThreadSanitizer this is the case that showed a report inside OpenCV's imgcodecs.)
TEST(ImageCodec, JpegsEncodeOnTwoThreadsAtOnce) {
  ColorImage small(160, 120), big(1600, 1200);
  for (size_t i = 0; i < small.rgb.size(); ++i) small.rgb[i] = uint8_t(i * 31);
  for (size_t i = 0; i < big.rgb.size(); ++i) big.rgb[i] = uint8_t(i * 17);
  std::atomic<bool> go{false};
  std::atomic<int> big_ok{0};
  std::thread still([&] {
    while (!go) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    for (int k = 0; k < 4; ++k)
      if (auto j = EncodeColorJpeg(big, 90); j.ok() && DecodeColor(*j).ok()) ++big_ok;
  });
  int small_ok = 0;
  for (int k = 0; k < 40; ++k) {
    if (auto j = EncodeColorJpeg(small, 80); j.ok() && DecodeColor(*j).ok()) ++small_ok;
    go = true;
  }
  still.join();
  EXPECT_EQ(small_ok, 40);
  EXPECT_EQ(big_ok, 4);
}

TEST(ImageCodec, DepthPngIsLossless) {
  DepthImage d(64, 48, 1e-3);
  for (size_t i = 0; i < d.data.size(); ++i) d.data[i] = uint16_t((i * 7919) % 65536);
  auto png = EncodeDepthPng(d);
  ASSERT_TRUE(png.ok());
  auto back = DecodeDepthPng(*png, 1e-3);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->data, d.data);
}

TEST(ImageCodec, CorruptImagesAreErrorsNotCrashes) {
  std::vector<uint8_t> junk(100, 0x42);
  EXPECT_FALSE(DecodeDepthPng(junk, 1e-3).ok());
  EXPECT_FALSE(DecodeColor(junk).ok());
  EXPECT_FALSE(DecodeColor({}).ok());
  ColorImage c(8, 8);
  auto png = EncodeColorPng(c);
  ASSERT_TRUE(png.ok());
  // An 8-bit colour PNG is not a depth image.
  auto d = DecodeDepthPng(*png, 1e-3);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("16-bit"), std::string::npos);
}

TEST(ImageCodec, ColourRoundTripsThroughPngExactly) {
  ColorImage c(4, 2);
  for (size_t i = 0; i < c.rgb.size(); ++i) c.rgb[i] = uint8_t(i * 9);
  auto back = DecodeColor(*EncodeColorPng(c));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->rgb, c.rgb);
}

TEST(ImageCodec, GreyPngRoundTripsAndItsSizeIsChecked) {
  std::vector<uint8_t> g(5 * 3);
  for (size_t i = 0; i < g.size(); ++i) g[i] = uint8_t(i * 17);
  auto png = EncodeGrayPng(5, 3, g);
  ASSERT_TRUE(png.ok());
  int w = 0, h = 0;
  auto back = DecodeGrayPng(*png, &w, &h);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(w, 5);
  EXPECT_EQ(h, 3);
  EXPECT_EQ(*back, g);
  auto wrong = EncodeGrayPng(4, 3, g);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("width x height"), std::string::npos);
}

// Grey from colour weighs the channels as ITU-R BT.601 does (0.299 R + 0.587 G + 0.114 B), so a
// red pixel and a blue one come out 76 and 29: swapped channels anywhere between the RGB image and
// OpenCV's BGR would give 29 and 76.
TEST(ImageCodec, GreyFromColourWeighsTheChannelsInRgbOrder) {
  ColorImage c(2, 1);
  c.rgb = {255, 0, 0, 0, 0, 255};
  auto png = EncodeColorPng(c);
  ASSERT_TRUE(png.ok());
  int w = 0, h = 0;
  auto g = DecodeGray(*png, &w, &h);
  ASSERT_TRUE(g.ok());
  ASSERT_EQ(w, 2);
  ASSERT_EQ(h, 1);
  EXPECT_NEAR((*g)[0], 76, 1);
  EXPECT_NEAR((*g)[1], 29, 1);
}

// JPEG is lossy; on a smooth image at quality 92 the error is a few levels, and the channels keep
// their order (a red-to-blue ramp stays red on the left).
TEST(ImageCodec, ColourJpegKeepsChannelOrderWithinItsLoss) {
  ColorImage c(64, 48);
  for (int v = 0; v < c.height; ++v)
    for (int u = 0; u < c.width; ++u) {
      uint8_t* p = &c.rgb[(size_t(v) * c.width + u) * 3];
      p[0] = uint8_t(255 - u * 4), p[1] = uint8_t(v * 5), p[2] = uint8_t(u * 4);
    }
  auto jpeg = EncodeColorJpeg(c, 92);
  ASSERT_TRUE(jpeg.ok());
  ASSERT_GT(jpeg->size(), 2u);
  EXPECT_EQ((*jpeg)[0], 0xFF);  // a JPEG's SOI marker
  EXPECT_EQ((*jpeg)[1], 0xD8);
  auto back = DecodeColor(*jpeg);
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->width, 64);
  ASSERT_EQ(back->height, 48);
  double sum = 0;
  for (size_t i = 0; i < c.rgb.size(); ++i) sum += std::abs(int(back->rgb[i]) - int(c.rgb[i]));
  EXPECT_LT(sum / double(c.rgb.size()), 3.0);
  const uint8_t* left = &back->rgb[(size_t(24) * 64 + 2) * 3];
  EXPECT_GT(left[0], 200);
  EXPECT_LT(left[2], 50);
}

TEST(ImageCodec, ReducedGreyDecodeShrinksByTheFactorAndRefusesOthers) {
  ColorImage c(64, 48);
  for (auto& b : c.rgb) b = 128;
  auto jpeg = EncodeColorJpeg(c, 92);
  ASSERT_TRUE(jpeg.ok());
  for (int factor : {2, 4, 8}) {
    int w = 0, h = 0;
    auto g = DecodeGrayReduced(*jpeg, factor, &w, &h);
    ASSERT_TRUE(g.ok()) << factor;
    EXPECT_EQ(w, 64 / factor);
    EXPECT_EQ(h, 48 / factor);
    ASSERT_EQ(g->size(), size_t(w) * size_t(h));
    EXPECT_NEAR((*g)[0], 128, 2);
  }
  int w = 0, h = 0;
  auto png = EncodeColorPng(c);
  ASSERT_TRUE(png.ok());
  ASSERT_TRUE(DecodeGrayReduced(*png, 4, &w, &h).ok());  // other formats are decoded and resized
  EXPECT_EQ(w, 16);
  EXPECT_EQ(h, 12);
  auto bad = DecodeGrayReduced(*jpeg, 3, &w, &h);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("got 3"), std::string::npos);
  EXPECT_FALSE(DecodeGrayReduced({}, 4, &w, &h).ok());
}

}  // namespace
}  // namespace hair
