#include "common/codec/depth_codec.h"

#include <gtest/gtest.h>

#include <random>

namespace hair {
namespace {

// A Kinect-like frame: a sloped surface in millimetres, disparity terraces, holes in blobs and specks.
DepthImage Synthetic(int w, int h, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  DepthImage d(w, h);
  for (int v = 0; v < h; ++v)
    for (int x = 0; x < w; ++x) {
      double z = 900 + 0.8 * x + 0.3 * v + 30 * std::sin(x * 0.02) * std::cos(v * 0.03);
      z = std::round(z / 3) * 3 + (u(rng) < 0.2 ? 1 : 0);
      bool hole = (std::hypot(x - 0.3 * w, v - 0.5 * h) < 0.1 * w) || u(rng) < 0.02;
      d.at(x, v) = hole ? 0 : uint16_t(z);
    }
  return d;
}

TEST(DepthCodec, RoundTripsExactly) {
  for (auto [w, h] : {std::pair{640, 480}, {1, 1}, {7, 3}, {641, 2}}) {
    DepthImage d = Synthetic(w, h, uint64_t(w * 31 + h));
    auto s = EncodeDepthLossless(d);
    auto back = DecodeDepthLossless(s, 1e-3);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->width, w);
    EXPECT_EQ(back->data, d.data) << w << "x" << h;
  }
}

TEST(DepthCodec, ExtremesRoundTrip) {
  DepthImage zeros(64, 8), full(64, 8), noise(64, 8);
  std::fill(full.data.begin(), full.data.end(), 65535);
  std::mt19937_64 rng(5);
  for (auto& p : noise.data) p = uint16_t(rng());
  for (const DepthImage* d : {&zeros, &full, &noise}) {
    auto back = DecodeDepthLossless(EncodeDepthLossless(*d), 1e-3);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->data, d->data);
  }
  // Smooth surfaces compress; noise does not blow up by more than the escape overhead.
  EXPECT_LT(EncodeDepthLossless(zeros).size(), kDepthCodecHeaderBytes + 80);
  EXPECT_LT(EncodeDepthLossless(noise).size(), noise.data.size() * 2 * 3 / 2);
}

TEST(DepthCodec, CompressesKinectLikeFrames) {
  DepthImage d = Synthetic(640, 480, 1);
  auto s = EncodeDepthLossless(d);
  EXPECT_GT(double(d.data.size() * 2) / s.size(), 4.0);
}

TEST(DepthCodec, EveryTruncationIsAnError) {
  auto s = EncodeDepthLossless(Synthetic(64, 48, 2));
  for (size_t n = 0; n < s.size(); n += std::max<size_t>(1, s.size() / 200)) {
    auto r = DecodeDepthLossless(std::span<const uint8_t>(s.data(), n), 1e-3);
    EXPECT_FALSE(r.ok()) << "length " << n << " of " << s.size();
  }
}

TEST(DepthCodec, BitFlipsAreCaught) {
  auto s = EncodeDepthLossless(Synthetic(64, 48, 3));
  std::mt19937_64 rng(9);
  int caught = 0;
  for (int t = 0; t < 400; ++t) {
    auto bad = s;
    size_t byte = rng() % bad.size();
    bad[byte] ^= uint8_t(1u << (rng() % 8));
    if (!DecodeDepthLossless(bad, 1e-3).ok()) ++caught;
  }
  // The checksum or a structural check catches every flip.
  EXPECT_EQ(caught, 400);
}

TEST(DepthCodec, ForeignBytesAreRefused) {
  std::vector<uint8_t> junk(200, 0xAB);
  auto r = DecodeDepthLossless(junk, 1e-3);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("magic"), std::string::npos);
  auto s = EncodeDepthLossless(Synthetic(16, 16, 4));
  std::mt19937_64 rng(1);
  for (size_t i = kDepthCodecHeaderBytes; i < s.size(); ++i) s[i] = uint8_t(rng());
  EXPECT_FALSE(DecodeDepthLossless(s, 1e-3).ok());
}

}  // namespace
}  // namespace hair
