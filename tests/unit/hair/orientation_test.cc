#include "server/hair/orientation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

namespace hair::strands {
namespace {

constexpr double kPi = std::numbers::pi;

// A w x h grey photo, grey(x, y) in 0..255.
ColorImage Grey(int w, int h, const std::function<double(int, int)>& grey) {
  ColorImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto g = uint8_t(std::clamp(std::lround(grey(x, y)), 0L, 255L));
      for (int c = 0; c < 3; ++c) img.rgb[(size_t(y) * w + x) * 3 + c] = g;
    }
  return img;
}

// Undirected difference of two angles, degrees (0..90).
double AngleDiffDeg(double a, double b) {
  double d = std::fmod(std::abs(a - b), kPi);
  return std::min(d, kPi - d) * 180 / kPi;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[size_t(q * double(v.size() - 1))];
}

TEST(OrientationOptions, DefaultsAreValid) { EXPECT_TRUE(OrientationOptions{}.Validate().ok()); }

TEST(OrientationOptions, ValidateNamesTheField) {
  OrientationOptions o;
  o.num_orientations = 8;
  EXPECT_NE(o.Validate().message().find("num_orientations"), std::string::npos) << o.Validate().message();
  o = {};
  o.gabor_wavelength_px = 1;
  EXPECT_NE(o.Validate().message().find("gabor_wavelength_px"), std::string::npos);
  o = {};
  o.refinement_passes = 9;
  EXPECT_NE(o.Validate().message().find("refinement_passes"), std::string::npos);
  o = {};
  o.working_width_px = 4;
  EXPECT_NE(o.Validate().message().find("working_width_px"), std::string::npos);
}

TEST(ComputeOrientationField, RefusesAMaskOfAnotherSize) {
  const ColorImage img = Grey(64, 48, [](int, int) { return 128.0; });
  auto r = ComputeOrientationField({}, img, Mask(32, 48, 255));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("mask"), std::string::npos);
  EXPECT_FALSE(ComputeOrientationField({}, img, Mask(64, 48, 0)).ok());  // no hair pixel
}

// Straight stripes of period 4 px at 30 deg on the left half, flat grey with sensor-like noise on
// the right. At full resolution (the working width is the photo's).
TEST(ComputeOrientationField, FindsTheAngleOfStraightStripesAndNotOfFlatNoise) {
  const double stripe = kPi / 6;  // 30 deg from +x toward +y
  const Eigen::Vector2d normal(-std::sin(stripe), std::cos(stripe));
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 2.0);
  const int w = 240, h = 160;
  const ColorImage img = Grey(w, h, [&](int x, int y) {
    if (x < w / 2) return 128 + 60 * std::cos(2 * kPi * normal.dot(Eigen::Vector2d(x, y)) / 4.0);
    return 128 + noise(rng);
  });
  OrientationOptions o;
  o.working_width_px = w;
  auto r = ComputeOrientationField(o, img, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->field.width, w);
  EXPECT_DOUBLE_EQ(r->scale, 1.0);
  std::vector<double> err, conf_stripes, conf_flat;
  for (int y = 12; y < h - 12; ++y)
    for (int x = 12; x < w - 12; ++x) {
      if (x < w / 2 - 12) {
        err.push_back(AngleDiffDeg(r->field.angle(x, y), stripe));
        conf_stripes.push_back(r->field.conf(x, y));
      } else if (x > w / 2 + 12) {
        conf_flat.push_back(r->field.conf(x, y));
      }
    }
  // 32 bins are 5.6 deg apart; the parabola through the best three puts straight stripes within a
  // degree or two.
  EXPECT_LT(Quantile(err, 0.5), 1.5);
  EXPECT_LT(Quantile(err, 0.95), 3.0);
  EXPECT_GT(Quantile(conf_stripes, 0.5), 0.6);
  EXPECT_LT(Quantile(conf_flat, 0.95), 0.15);
}

// Concentric circles of period 8 px at full resolution, filtered at half: the stripes there are
// 4 px apart, near the filters' wavelength, and the field is on the half-resolution grid.
TEST(ComputeOrientationField, FollowsCurvedStripesOnAHalfLevel) {
  const int w = 400, h = 400;
  const Eigen::Vector2d c(200, 200);
  const ColorImage img = Grey(w, h, [&](int x, int y) { return 128 + 60 * std::cos(2 * kPi * (Eigen::Vector2d(x, y) - c).norm() / 8.0); });
  Mask mask(w, h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r = (Eigen::Vector2d(x, y) - c).norm();
      if (r > 40 && r < 150) mask.at(x, y) = 255;
    }
  OrientationOptions o;
  o.working_width_px = 200;
  auto r = ComputeOrientationField(o, img, mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->field.width, 200);
  ASSERT_EQ(r->field.height, 200);
  EXPECT_DOUBLE_EQ(r->scale, 0.5);
  std::vector<double> err, conf;
  for (int y = 0; y < r->field.height; ++y)
    for (int x = 0; x < r->field.width; ++x) {
      const Eigen::Vector2d full((x + 0.5) / r->scale - 0.5, (y + 0.5) / r->scale - 0.5);
      const Eigen::Vector2d radial = full - c;
      const double rad = radial.norm();
      if (rad < 50 || rad > 140) continue;
      const double tangent = std::atan2(radial.x(), -radial.y());  // perpendicular to the radius
      err.push_back(AngleDiffDeg(r->field.angle(x, y), tangent));
      conf.push_back(r->field.conf(x, y));
    }
  ASSERT_GT(err.size(), 1000u);
  // Curvature and the half-pixel sampling cost a little over straight stripes.
  EXPECT_LT(Quantile(err, 0.5), 2.0);
  EXPECT_LT(Quantile(err, 0.95), 5.0);
  EXPECT_GT(Quantile(conf, 0.5), 0.6);
  // Outside the mask's box (and its margin) nothing was filtered.
  EXPECT_EQ(r->field.conf(2, 2), 0.f);
  EXPECT_EQ(r->summary.passes, 2);
  EXPECT_TRUE(r->summary.converged());
}

}  // namespace
}  // namespace hair::strands
