#include "common/codec/jpeg_region.h"

#include <gtest/gtest.h>

#include <random>

#include "common/codec/image_codec.h"

namespace hair {
namespace {

// A textured 1000x700 colour image as JPEG, and its full grey decode to compare against.
struct Fixture {
  Bytes jpeg;
  std::vector<uint8_t> grey;
  int w = 0, h = 0;
};

Fixture Make() {
  ColorImage im(1000, 700);
  std::mt19937 rng(3);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = uint8_t((i / 3 % 1000) / 4 + (i / 3000 % 256) / 3 + rng() % 16);
  Fixture f;
  f.jpeg = *EncodeColorJpeg(im, 90);
  f.grey = *DecodeGray(f.jpeg, &f.w, &f.h);
  return f;
}

TEST(JpegRegion, MatchesTheFullDecodeInsideTheRectangle) {
  Fixture f = Make();
  for (auto [x0, y0, w, h] : std::vector<std::array<int, 4>>{{0, 0, 100, 50}, {333, 217, 250, 181}, {901, 650, 500, 500}}) {
    auto r = DecodeJpegGrayRegion(f.jpeg, x0, y0, w, h);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->full_width, 1000);
    EXPECT_EQ(r->full_height, 700);
    EXPECT_LE(r->x0, x0);
    EXPECT_EQ(r->y0, y0);
    EXPECT_GE(r->x0 + r->width, std::min(1000, x0 + w));
    EXPECT_EQ(r->y0 + r->height, std::min(700, y0 + h));
    int differ = 0;
    for (int y = 0; y < r->height; ++y)
      for (int x = 0; x < r->width; ++x)
        differ += std::abs(int(r->pixels[size_t(y * r->width + x)]) - int(f.grey[size_t((y + r->y0) * f.w + x + r->x0)])) > 1;
    EXPECT_EQ(differ, 0) << "region " << x0 << "," << y0;
  }
}

TEST(JpegRegion, ACorruptOrTruncatedJpegIsAnError) {
  Fixture f = Make();
  Bytes cut(f.jpeg.begin(), f.jpeg.begin() + 200);
  EXPECT_FALSE(DecodeJpegGrayRegion(cut, 0, 600, 100, 50).ok());
  // Cut in the middle of the scan: libjpeg itself would only warn and fill in grey.
  Bytes half(f.jpeg.begin(), f.jpeg.begin() + std::ptrdiff_t(f.jpeg.size() / 2));
  auto r = DecodeJpegGrayRegion(half, 0, 600, 100, 50);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("JPEG"), std::string::npos) << r.status().ToString();
  EXPECT_TRUE(DecodeJpegGrayRegion(half, 0, 0, 100, 50).ok()) << "rows before the cut decode";
  EXPECT_FALSE(DecodeJpegGrayRegion(Bytes{1, 2, 3, 4, 5, 6}, 0, 0, 10, 10).ok());
  EXPECT_FALSE(DecodeJpegGrayRegion(Bytes{}, 0, 0, 10, 10).ok());
}

// Sets the size a JPEG's frame header (SOF0 or SOF2) declares.
Bytes WithDeclaredSize(Bytes jpeg, int width, int height) {
  for (size_t i = 2; i + 9 < jpeg.size(); ++i)
    if (jpeg[i] == 0xff && (jpeg[i + 1] == 0xc0 || jpeg[i + 1] == 0xc2)) {
      jpeg[i + 5] = uint8_t(height >> 8), jpeg[i + 6] = uint8_t(height);
      jpeg[i + 7] = uint8_t(width >> 8), jpeg[i + 8] = uint8_t(width);
      return jpeg;
    }
  ADD_FAILURE() << "no frame header";
  return jpeg;
}

// A 1 kB still that declares 60000 x 60000 pixels is refused by its header, before a decoder
// allocates the gigabytes such an image needs (a progressive one buffers every coefficient).
TEST(JpegRegion, AStillThatDeclaresMorePixelsThanAnyCameraIsRefusedBeforeDecoding) {
  Fixture f = Make();
  auto size = ReadJpegSize(f.jpeg);
  ASSERT_TRUE(size.ok()) << size.status().ToString();
  EXPECT_EQ(size->width, 1000);
  EXPECT_EQ(size->height, 700);
  const Bytes huge = WithDeclaredSize(f.jpeg, 60000, 60000);
  EXPECT_EQ(ReadJpegSize(huge)->width, 60000);
  auto region = DecodeJpegGrayRegion(huge, 0, 0, 16, 16);
  ASSERT_FALSE(region.ok());
  EXPECT_NE(region.status().message().find("60000 x 60000"), std::string::npos) << region.status().ToString();
  int w = 0, h = 0;
  auto reduced = DecodeGrayReduced(huge, 4, &w, &h);
  ASSERT_FALSE(reduced.ok());
  EXPECT_NE(reduced.status().message().find("60000 x 60000"), std::string::npos) << reduced.status().ToString();
  EXPECT_FALSE(DecodeColor(huge).ok());
  // Within the bound (12000 x 8000 = 96 MP) the header is no reason to refuse; the cut body is.
  EXPECT_TRUE(CheckDeclaredImageSize(WithDeclaredSize(f.jpeg, 12000, 8000), "still").ok());
  // A PNG's IHDR is read the same way.
  ColorImage small(4, 3);
  Bytes png = *EncodeColorPng(small);
  EXPECT_TRUE(CheckDeclaredImageSize(png, "png").ok());
  png[16] = 0, png[17] = 1, png[18] = 0, png[19] = 0;  // width 65536
  png[20] = 0, png[21] = 1, png[22] = 0, png[23] = 0;  // height 65536
  auto big_png = DecodeColor(png);
  ASSERT_FALSE(big_png.ok());
  EXPECT_NE(big_png.status().message().find("65536 x 65536"), std::string::npos) << big_png.status().ToString();
}

}  // namespace
}  // namespace hair
