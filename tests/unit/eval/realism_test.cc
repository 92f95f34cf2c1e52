#include "server/eval/realism.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace hair::eval {
namespace {

TEST(RealismOptions, DefaultsAreValid) { EXPECT_TRUE(RealismOptions{}.Validate().ok()); }
TEST(RealismTargets, DefaultsAreValid) { EXPECT_TRUE(RealismTargets{}.Validate().ok()); }

TEST(RealismOptions, BadValuesAreRefused) {
  RealismOptions o;
  o.erode_px = 8;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.spread_low_percentile = 96;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.tensor_sigma_px = 0;
  EXPECT_FALSE(o.Validate().ok());
}

struct Photo {
  ColorImage image;
  std::vector<uint8_t> mask;
};

// A w x h grey photo, grey(x, y) in 0..255, with the hair mask a centred box bw x bh.
Photo Grey(int w, int h, int bw, int bh, const std::function<double(int, int)>& grey) {
  Photo p{ColorImage(w, h), std::vector<uint8_t>(size_t(w) * h, 0)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const uint8_t g = uint8_t(std::clamp(std::lround(grey(x, y)), 0L, 255L));
      for (int c = 0; c < 3; ++c) p.image.rgb[(size_t(y) * w + x) * 3 + c] = g;
      if (x >= (w - bw) / 2 && x < (w + bw) / 2 && y >= (h - bh) / 2 && y < (h + bh) / 2) p.mask[size_t(y) * w + x] = 255;
    }
  return p;
}

// Parallel stripes at 30 degrees, period `period` px: every pixel is oriented the same way.
std::function<double(int, int)> Stripes(double period) {
  const double c = std::cos(0.5236), s = std::sin(0.5236);
  return [=](int x, int y) { return 128 + 80 * std::sin(2 * M_PI * (c * x + s * y) / period); };
}

TEST(MeasureHairRealism, ParallelStripesAreFullyCoherent) {
  const Photo p = Grey(500, 400, 400, 300, Stripes(12));
  auto r = MeasureHairRealism({}, p.image, p.mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_DOUBLE_EQ(r->scale, 1.0);              // the mask is already 400 px wide
  EXPECT_EQ(r->pixels, (400 - 8) * (300 - 8));  // eroded by 4 px on each side
  EXPECT_EQ(r->coherence_pixels, r->pixels);
  EXPECT_GT(r->median_coherence, 0.95);
  EXPECT_DOUBLE_EQ(r->coherent_share, 1.0);
}

// Pixel noise has no orientation: isotropic noise gives a coherence of about 0.2 to 0.3.
TEST(MeasureHairRealism, NoiseIsIncoherent) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(128, 40);
  const Photo p = Grey(500, 400, 400, 300, [&](int, int) { return g(rng); });
  auto r = MeasureHairRealism({}, p.image, p.mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(r->median_coherence, 0.4);
  EXPECT_LT(r->coherent_share, 0.2);
  EXPECT_GT(r->fine_contrast, 0.2);  // noise of 40 grey levels is mostly fine detail
}

// The photo is measured at the scale that makes the mask 400 px wide: the same stripes photographed
// at twice the resolution give the same figures.
TEST(MeasureHairRealism, ResizesTheMaskTo400Px) {
  const Photo a = Grey(500, 400, 400, 300, Stripes(16));
  const Photo b = Grey(1000, 800, 800, 600, Stripes(32));
  auto ra = MeasureHairRealism({}, a.image, a.mask);
  auto rb = MeasureHairRealism({}, b.image, b.mask);
  ASSERT_TRUE(ra.ok() && rb.ok());
  EXPECT_DOUBLE_EQ(rb->scale, 0.5);
  EXPECT_NEAR(rb->pixels, ra->pixels, 0.01 * ra->pixels);
  EXPECT_NEAR(rb->median_coherence, ra->median_coherence, 0.02);
  EXPECT_NEAR(rb->luminance_spread, ra->luminance_spread, 0.03 * ra->luminance_spread);
  EXPECT_NEAR(rb->fine_contrast, ra->fine_contrast, 0.05 * ra->fine_contrast);
}

// 30 % of the hair at sRGB grey 119 (L* 50.0), 70 % white (L* 100): p5 = 50, p50 = p95 = 100, so
// the spread is 0.5. Each side is flat, so fine contrast comes from the one edge only. Tolerance:
// 8-bit Lab rounds L* to 100/255.
TEST(MeasureHairRealism, SpreadIsThePercentileRangeOverTheMedianLightness) {
  const Photo p = Grey(500, 400, 400, 300, [](int x, int) { return x < 50 + 120 ? 119.0 : 255.0; });
  auto r = MeasureHairRealism({}, p.image, p.mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->median_lightness, 100.0, 0.5);
  EXPECT_NEAR(r->luminance_spread, 0.5, 0.01);
  EXPECT_LT(r->fine_contrast, 0.1);
}

// A smooth ramp has no fine detail and a flat photo no orientation at all.
TEST(MeasureHairRealism, SmoothAndFlatPhotosHaveNoFineContrast) {
  const Photo ramp = Grey(500, 400, 400, 300, [](int x, int) { return 60 + 0.3 * x; });
  auto r = MeasureHairRealism({}, ramp.image, ramp.mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(r->fine_contrast, 0.005);
  EXPECT_GT(r->luminance_spread, 0.5);
  const Photo flat = Grey(500, 400, 400, 300, [](int, int) { return 128.0; });
  r = MeasureHairRealism({}, flat.image, flat.mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->coherence_pixels, 0);
  EXPECT_DOUBLE_EQ(r->luminance_spread, 0.0);
  EXPECT_DOUBLE_EQ(r->fine_contrast, 0.0);
}

TEST(MeasureHairRealism, RefusesMasksItCannotMeasure) {
  Photo p = Grey(500, 400, 400, 300, Stripes(12));
  EXPECT_FALSE(MeasureHairRealism({}, p.image, std::span<const uint8_t>(p.mask).first(1000)).ok());
  const std::vector<uint8_t> empty(p.mask.size(), 0);
  EXPECT_FALSE(MeasureHairRealism({}, p.image, empty).ok());
  // 400 x 6 px: wide enough to keep its scale, too thin to survive a 9 x 9 erosion.
  const Photo thin = Grey(500, 400, 400, 6, Stripes(12));
  auto r = MeasureHairRealism({}, thin.image, thin.mask);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("too thin"), std::string::npos);
  const Photo black = Grey(500, 400, 400, 300, [](int, int) { return 0.0; });
  EXPECT_FALSE(MeasureHairRealism({}, black.image, black.mask).ok());
}

TEST(MedianRealism, TakesTheMedianOfEachStatisticAndSumsPixels) {
  std::vector<RealismStats> s(3);
  s[0].median_coherence = 0.3, s[1].median_coherence = 0.9, s[2].median_coherence = 0.5;
  s[0].fine_contrast = 0.2, s[1].fine_contrast = 0.1, s[2].fine_contrast = 0.3;
  s[0].pixels = 10, s[1].pixels = 20, s[2].pixels = 30;
  const RealismStats m = MedianRealism(s);
  EXPECT_DOUBLE_EQ(m.median_coherence, 0.5);
  EXPECT_DOUBLE_EQ(m.fine_contrast, 0.2);
  EXPECT_EQ(m.pixels, 60);
}

std::vector<std::string> Failing(const std::vector<RealismTargetCheck>& checks) {
  std::vector<std::string> out;
  for (const auto& c : checks)
    if (!c.pass) out.push_back(c.statistic);
  return out;
}

// Figures from issue 12's table: today's simulated wavy hair fails every target, the real
// photos' medians pass theirs, and straight coherence is too much for curls.
TEST(CheckRealismTargets, NamesTheTargetsThatFail) {
  RealismStats sim_wavy{0.35, 0.22, 0.25, 0.07};
  auto c = CheckRealismTargets({}, "wavy", sim_wavy);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(Failing(*c), (std::vector<std::string>{"median_coherence", "coherent_share", "luminance_spread", "fine_contrast"}));
  RealismStats real_straight{0.79, 0.90, 1.52, 0.155};
  c = CheckRealismTargets({}, "straight", real_straight);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(Failing(*c).empty());
  RealismStats real_curly{0.55, 0.57, 1.68, 0.198};
  c = CheckRealismTargets({}, "curly", real_curly);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(Failing(*c).empty());
  c = CheckRealismTargets({}, "curly", real_straight);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(Failing(*c), (std::vector<std::string>{"median_coherence"}));
  EXPECT_EQ(c->front().requirement, "in [0.45, 0.70]");
  EXPECT_FALSE(CheckRealismTargets({}, "afro", real_curly).ok());
}

}  // namespace
}  // namespace hair::eval
