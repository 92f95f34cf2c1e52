#include "common/codec/image_codec.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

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

}  // namespace
}  // namespace hair
