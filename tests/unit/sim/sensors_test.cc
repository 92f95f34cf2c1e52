// The Kinect depth model against its published numbers, on a rendered flat wall.
#include "common/sim/sensors.h"
#include "common/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace hair::sim {
namespace {

TEST(ColorSensorOptions, DefaultsAreValid) {
  EXPECT_TRUE(ColorSensorOptions{}.Validate().ok());
  ColorSensorOptions dark;
  dark.exposure = 0;
  EXPECT_NE(dark.Validate().message().find("exposure"), std::string::npos);
  StationRenderOptions render;
  render.dslr_sensor.noise_counts = -1;
  EXPECT_NE(render.Validate().message().find("DSLR: colour sensor noise_counts"), std::string::npos) << render.Validate().message();
}

Frame Wall(double z, const Eigen::Vector3f& normal, Material m = Material::kBackdrop) {
  Frame f;
  f.width = 640;
  f.height = 480;
  f.z_m.assign(640 * 480, float(z));
  f.material.assign(640 * 480, m);
  f.normal.assign(640 * 480, normal);
  return f;
}

TEST(KinectDepth, DefaultsAreValid) { EXPECT_TRUE(KinectDepthOptions{}.Validate().ok()); }

TEST(KinectDepth, NoiseFollowsKhoshelhamAndDisparityIsQuantised) {
  KinectDepthOptions o;
  o.dropout = 0;
  std::mt19937_64 rng(3);
  const double z = 1.2;
  DepthImage d = SimulateKinectDepth(Wall(z, {0, 0, -1}), 580.0, {0, 0}, o, 1e-4, rng);
  double sum = 0, sum2 = 0;
  size_t n = 0;
  std::map<uint16_t, int> levels;
  for (uint16_t c : d.data) {
    if (!c) continue;
    double v = c * 1e-4;
    sum += v;
    sum2 += v * v;
    ++n;
    ++levels[c];
  }
  ASSERT_GT(n, 300000u);
  double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // sigma_z = 1.4e-3 * z^2 = 2.0 mm; 1/8 px disparity steps (4.1 mm here) add step^2/12 in quadrature.
  double step = z * z / (0.075 * 580.0) * 0.125;
  double expect = std::sqrt(std::pow(1.4e-3 * z * z, 2) + step * step / 12);
  EXPECT_NEAR(sd, expect, 0.15 * expect) << "sd " << sd << " expected " << expect;
  EXPECT_NEAR(mean, z, 0.5e-3);
  // Readings fall on the quantised disparities bf / (k / 8) only.
  for (const auto& [c, count] : levels) {
    double disparity = 0.075 * 580.0 / (c * 1e-4);
    double k = disparity * 8;
    EXPECT_NEAR(k, std::round(k), 0.05) << "depth " << c * 1e-4 << " m is not on a disparity step";
  }
  EXPECT_LE(levels.size(), 8u);
}

TEST(KinectDepth, GrazingSurfacesAndOutOfRangeGiveHoles) {
  KinectDepthOptions o;
  std::mt19937_64 rng(1);
  Eigen::Vector3f grazing(std::sin(85 * M_PI / 180), 0, -std::cos(85 * M_PI / 180));
  DepthImage g = SimulateKinectDepth(Wall(1.2, grazing), 580, {0, 0}, o, 1e-3, rng);
  // The wall's normal is fixed, so only the central columns see it at 85 degrees; farther out the
  // viewing ray turns towards the normal.
  size_t valid = 0, central = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 300; u < 340; ++u, ++central) valid += g.at(u, v) != 0;
  EXPECT_LT(valid, central / 50);
  DepthImage far = SimulateKinectDepth(Wall(5.0, {0, 0, -1}), 580, {0, 0}, o, 1e-3, rng);
  for (uint16_t c : far.data) ASSERT_EQ(c, 0);
}

TEST(KinectDepth, RandomDropoutRate) {
  KinectDepthOptions o;
  o.dropout = 0.05;
  std::mt19937_64 rng(2);
  DepthImage d = SimulateKinectDepth(Wall(1.0, {0, 0, -1}), 580, {0, 0}, o, 1e-3, rng);
  size_t holes = 0;
  for (uint16_t c : d.data) holes += c == 0;
  EXPECT_NEAR(double(holes) / d.data.size(), 0.05, 0.005);
}

TEST(KinectDepth, TheIrToDepthOffsetShiftsTheImage) {
  KinectDepthOptions o;
  o.dropout = 0;
  o.noise_k = 0;
  Frame f = Wall(2.0, {0, 0, -1});
  f.z_m[f.Index(300, 200)] = 1.0f;  // one near pixel in the IR geometry
  std::mt19937_64 rng(1);
  DepthImage d = SimulateKinectDepth(f, 580, {5, 4}, o, 1e-3, rng);
  // Depth pixel (u, v) shows IR pixel (u + 5, v + 4).
  EXPECT_NEAR(d.at(295, 196) * 1e-3, 1.0, 0.01);
  EXPECT_NEAR(d.at(300, 200) * 1e-3, 2.0, 0.05);
  // The last 5 columns and 4 rows have no IR pixel behind them.
  EXPECT_EQ(d.at(639, 100), 0);
  EXPECT_EQ(d.at(100, 479), 0);
}

TEST(KinectDepth, FarSideOfADepthEdgeIsAHole) {
  KinectDepthOptions o;
  o.dropout = 0;
  Frame f = Wall(2.0, {0, 0, -1});
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 320; ++u) f.z_m[f.Index(u, v)] = 1.0f;
  std::mt19937_64 rng(1);
  DepthImage d = SimulateKinectDepth(f, 580, {0, 0}, o, 1e-3, rng);
  EXPECT_NE(d.at(319, 240), 0);  // the near side keeps its reading
  EXPECT_EQ(d.at(320, 240), 0);  // the far side right at the edge is lost
  EXPECT_NE(d.at(330, 240), 0);
}

}  // namespace
}  // namespace hair::sim
