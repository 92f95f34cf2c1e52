// The Kinect depth model against its published numbers on a rendered flat wall, its persistent
// holes on hair, and the DSLR's lens blur, noise and white balance.
#include "common/sim/sensors.h"
#include "common/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "common/geometry/depth.h"
#include "common/sim/hair_growth.h"
#include "common/sim/head.h"
#include "common/sim/rig.h"

namespace hair::sim {
namespace {

TEST(ColorSensorOptions, DefaultsAreValid) {
  EXPECT_TRUE(ColorSensorOptions{}.Validate().ok());
  ColorSensorOptions dark;
  dark.exposure = 0;
  EXPECT_NE(dark.Validate().message().find("exposure"), std::string::npos);
  StationRenderOptions render;
  render.rgb.noise_counts = -1;
  EXPECT_NE(render.Validate().message().find("Kinect RGB: colour sensor noise_counts"), std::string::npos) << render.Validate().message();
}

const double kDarkBrown = HairIrAlbedo({0.10, 0.06, 0.035});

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
  DepthImage d = SimulateKinectDepth(Wall(z, {0, 0, -1}), 580.0, {0, 0}, o, kDarkBrown, 1e-4, rng);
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
  DepthImage g = SimulateKinectDepth(Wall(1.2, grazing), 580, {0, 0}, o, kDarkBrown, 1e-3, rng);
  // The wall's normal is fixed, so only the central columns see it at 85 degrees; farther out the
  // viewing ray turns towards the normal.
  size_t valid = 0, central = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 300; u < 340; ++u, ++central) valid += g.at(u, v) != 0;
  EXPECT_LT(valid, central / 50);
  DepthImage far = SimulateKinectDepth(Wall(5.0, {0, 0, -1}), 580, {0, 0}, o, kDarkBrown, 1e-3, rng);
  for (uint16_t c : far.data) ASSERT_EQ(c, 0);
}

TEST(KinectDepth, RandomDropoutRate) {
  KinectDepthOptions o;
  o.dropout = 0.05;
  std::mt19937_64 rng(2);
  DepthImage d = SimulateKinectDepth(Wall(1.0, {0, 0, -1}), 580, {0, 0}, o, kDarkBrown, 1e-3, rng);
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
  DepthImage d = SimulateKinectDepth(f, 580, {5, 4}, o, kDarkBrown, 1e-3, rng);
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
  DepthImage d = SimulateKinectDepth(f, 580, {0, 0}, o, kDarkBrown, 1e-3, rng);
  EXPECT_NE(d.at(319, 240), 0);  // the near side keeps its reading
  EXPECT_EQ(d.at(320, 240), 0);  // the far side right at the edge is lost
  EXPECT_NE(d.at(330, 240), 0);
}

// A flat wall of hair (normals zero, as the strand renderer leaves them) seen at incidence
// theta_deg about the vertical axis, its centre at z_m.
Frame HairWall(double z_m, double theta_deg) {
  Frame f = Wall(z_m, Eigen::Vector3f::Zero(), Material::kHair);
  const double c = std::cos(theta_deg * M_PI / 180), s = std::sin(theta_deg * M_PI / 180);
  for (int v = 0; v < f.height; ++v)
    for (int u = 0; u < f.width; ++u) f.z_m[f.Index(u, v)] = float(z_m * c / (c - (u - 320.0) / 580.0 * s));
  return f;
}

double HoleFraction(const KinectStatic& k) {
  size_t holes = 0, hair = 0;
  for (int v = 10; v < k.height - 10; ++v)
    for (int u = 10; u < k.width - 10; ++u) {
      size_t i = size_t(v) * k.width + u;
      hair += k.hair[i];
      holes += k.hair_hole[i];
    }
  return double(holes) / double(hair);
}

TEST(KinectHairHoles, DarkerFartherAndMoreObliqueHairLosesMore) {
  KinectDepthOptions o;
  const double black = HairIrAlbedo({0.03, 0.025, 0.02}), blond = HairIrAlbedo({0.45, 0.32, 0.18});
  auto at = [&](double albedo, double z, double theta) { return HoleFraction(PrepareKinectDepth(HairWall(z, theta), 580, {0, 0}, o, albedo)); };
  const double dark = at(kDarkBrown, 1.2, 0);
  // Facing the camera (cos(incidence) ~ 1), the field is uniform, so the fraction is the model's probability.
  const double s = kDarkBrown * std::pow(1.2, -o.hair_hole_distance_exponent);
  EXPECT_NEAR(dark, 1 / (1 + std::pow(s / o.hair_hole_signal_50, o.hair_hole_steepness)), 0.03);
  EXPECT_GT(at(black, 1.2, 0), dark + 0.05);
  EXPECT_LT(at(blond, 1.2, 0), 0.5 * dark);
  EXPECT_GT(at(kDarkBrown, 1.8, 0), dark + 0.05);
  EXPECT_GT(at(kDarkBrown, 1.2, 60), dark + 0.05);
  // No such holes off the hair, and none when the model is off.
  for (uint8_t h : PrepareKinectDepth(Wall(1.2, {0, 0, -1}), 580, {0, 0}, o, kDarkBrown).hair_hole) ASSERT_EQ(h, 0);
  o.hair_hole_signal_50 = 0;
  EXPECT_EQ(at(kDarkBrown, 1.2, 0), 0.0);
}

TEST(KinectHairHoles, HolesAreBlobsAndTheSameInEveryFrame) {
  KinectDepthOptions o;
  const KinectStatic k = PrepareKinectDepth(HairWall(1.2, 0), 580, {0, 0}, o, kDarkBrown);
  const double rate = HoleFraction(k);
  ASSERT_GT(rate, 0.05);
  // The right neighbour of a hole is a hole far more often than the rate: clustered, not salt.
  size_t holes = 0, pairs = 0;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u + 1 < k.width; ++u) {
      size_t i = size_t(v) * k.width + u;
      if (!k.hair_hole[i]) continue;
      ++holes;
      pairs += k.hair_hole[i + 1];
    }
  EXPECT_GT(double(pairs) / double(holes), rate + 0.4);
  // Preparing again gives the same holes; another seed gives others; every frame keeps them.
  EXPECT_EQ(PrepareKinectDepth(HairWall(1.2, 0), 580, {0, 0}, o, kDarkBrown).hair_hole, k.hair_hole);
  KinectDepthOptions other = o;
  other.hair_hole_seed = 20;
  EXPECT_NE(PrepareKinectDepth(HairWall(1.2, 0), 580, {0, 0}, other, kDarkBrown).hair_hole, k.hair_hole);
  std::mt19937_64 rng(5);
  for (int frame = 0; frame < 2; ++frame) {
    DepthImage d = SimulateKinectDepth(k, o, 1e-3, rng);
    for (size_t i = 0; i < d.data.size(); ++i) {
      if (k.hair_hole[i]) {
        ASSERT_EQ(d.data[i], 0) << "pixel " << i << " frame " << frame;
      }
    }
  }
}

// A head with 3000 straight strands of the given colour in the studio.
Scene HairyHead(const Eigen::Vector3d& color) {
  Scene scene = MakeStudio();
  auto head = MakeHead({});
  EXPECT_TRUE(head.ok());
  scene.head = *head;
  HairOptions ho;
  ho.color = color;
  auto hair = GrowHair(*head, ho);
  EXPECT_TRUE(hair.ok());
  scene.hair = *hair;
  return scene;
}

struct StationHoles {
  double fraction = 0;  // of the true hair pixels, no depth after the temporal filter
  size_t hair_px = 0;
  std::vector<uint8_t> hole;  // per depth pixel, 1 = a hair pixel without depth
};

StationHoles HairHolesAfterTheFilter(const Scene& scene, const StationCalibration& station, uint64_t seed) {
  StationRenderOptions o;
  o.dslr = false;
  o.seed = seed;
  auto cap = RenderStation(scene, station, o);
  EXPECT_TRUE(cap.ok()) << cap.status().message();
  StationHoles h;
  h.hole.assign(cap->depth.data.size(), 0);
  size_t holes = 0;
  for (size_t i = 0; i < h.hole.size(); ++i) {
    if (cap->truth.hair_mask_depth[i] != 255) continue;
    ++h.hair_px;
    h.hole[i] = cap->depth.data[i] == 0;
    holes += h.hole[i];
  }
  h.fraction = double(holes) / double(std::max<size_t>(1, h.hair_px));
  return h;
}

TEST(KinectHairHoles, DarkBrownHairAtOnePointTwoMetresKeepsItsHolesThroughTheTemporalFilter) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  const StationCalibration& back = rig->truth.stations[2];
  const Scene dark = HairyHead({0.10, 0.06, 0.035});
  StationHoles a = HairHolesAfterTheFilter(dark, back, 1), b = HairHolesAfterTheFilter(dark, back, 2);
  StationHoles blond = HairHolesAfterTheFilter(HairyHead({0.45, 0.32, 0.18}), back, 1);
  std::printf("back station, after the 8-frame filter: dark brown %.1f %% of %zu hair px (frame seed 2: %.1f %%), blond %.1f %%\n", 100 * a.fraction,
              a.hair_px, 100 * b.fraction, 100 * blond.fraction);
  ASSERT_GT(a.hair_px, 10000u);
  EXPECT_GE(a.fraction, 0.10);
  EXPECT_LE(a.fraction, 0.30);
  EXPECT_LT(blond.fraction, 0.10);
  EXPECT_LT(blond.fraction, 0.5 * a.fraction);
  // Persistence: other frame noise, the same holes.
  size_t both = 0, either = 0;
  for (size_t i = 0; i < a.hole.size(); ++i) {
    both += a.hole[i] && b.hole[i];
    either += a.hole[i] || b.hole[i];
  }
  EXPECT_GT(double(both) / double(either), 0.9) << both << " of " << either;
}

// The same hair geometry in every colour: one render per station, the colour only changes the IR albedo.
TEST(KinectHairHoles, FractionsPerStationAndColour) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  const std::vector<std::pair<const char*, Eigen::Vector3d>> colours = {
      {"black", {0.03, 0.025, 0.02}}, {"dark brown", {0.10, 0.06, 0.035}}, {"medium brown", {0.20, 0.12, 0.07}}, {"blond", {0.45, 0.32, 0.18}}};
  const Scene scene = HairyHead(colours[1].second);
  std::vector<std::vector<double>> fraction(colours.size() + 1);  // the last row: dark brown without the persistent holes
  std::vector<size_t> hair_px;
  for (const StationCalibration& st : rig->truth.stations) {
    const StationViews views = RenderStationViews(scene, st);
    std::vector<uint8_t> truth(views.depth.z_m.size(), 0);
    const Eigen::Vector2i off = views.ir_to_depth_offset_px;
    size_t n = 0;
    for (int v = 0; v < views.ir.height; ++v)
      for (int u = 0; u < views.ir.width; ++u) {
        int su = u + off.x(), sv = v + off.y();
        if (su < 0 || sv < 0 || su >= views.ir.width || sv >= views.ir.height) continue;
        if (views.ir.material[views.ir.Index(su, sv)] == Material::kHair) n += truth[size_t(v) * views.ir.width + u] = 1;
      }
    hair_px.push_back(n);
    for (size_t c = 0; c <= colours.size(); ++c) {
      KinectDepthOptions o = StationKinect({}, st.station_id);
      if (c == colours.size()) o.hair_hole_signal_50 = 0;
      const KinectStatic k = PrepareKinectDepth(views.ir, views.ir_fx, off, o, HairIrAlbedo(colours[c == colours.size() ? 1 : c].second));
      std::mt19937_64 rng(uint64_t(st.station_id));
      std::vector<DepthImage> frames;
      for (int f = 0; f < 8; ++f) frames.push_back(SimulateKinectDepth(k, o, 1e-3, rng));
      const TemporalFilterResult filtered = TemporalFilter(frames);
      size_t holes = 0;
      for (size_t i = 0; i < truth.size(); ++i) holes += truth[i] && filtered.count[i] == 0;
      fraction[c].push_back(double(holes) / double(std::max<size_t>(1, n)));
    }
  }
  std::printf("hair pixels without depth after the 8-frame filter, %% (stations 1..4; hair px %zu %zu %zu %zu)\n", hair_px[0], hair_px[1], hair_px[2],
              hair_px[3]);
  std::vector<double> mean(fraction.size(), 0);
  for (size_t c = 0; c < fraction.size(); ++c) {
    const bool off = c == colours.size();
    std::printf("%-24s IR albedo %.3f:", off ? "dark brown, no hair holes" : colours[c].first, HairIrAlbedo(colours[off ? 1 : c].second));
    for (double f : fraction[c]) {
      std::printf(" %5.1f", 100 * f);
      mean[c] += f / double(fraction[c].size());
    }
    std::printf("  mean %.1f\n", 100 * mean[c]);
  }
  // Issue 19: dark brown hair at 1.2 m keeps 10..30 % holes on every station, the front one too.
  for (size_t st = 0; st < fraction[1].size(); ++st) {
    EXPECT_GE(fraction[1][st], 0.10) << "station " << st + 1;
    EXPECT_LE(fraction[1][st], 0.30) << "station " << st + 1;
  }
  for (size_t c = 1; c < colours.size(); ++c) EXPECT_LT(mean[c], mean[c - 1]) << colours[c].first;
  EXPECT_LT(mean.back(), 0.5 * mean[1]);
}

TEST(DslrSensorOptions, DefaultsAreValid) {
  EXPECT_TRUE(DslrSensorOptions{}.Validate().ok());
  DslrSensorOptions o;
  o.iso = 10;
  EXPECT_NE(o.Validate().message().find("iso"), std::string::npos) << o.Validate().message();
  StationRenderOptions render;
  render.dslr_sensor.f_number = 0.5;
  EXPECT_NE(render.Validate().message().find("DSLR: DSLR sensor f_number"), std::string::npos) << render.Validate().message();
}

TEST(DslrWhiteBalance, MatchedIsNeutralAndTungstenUnderCorrectedIsWarm) {
  Eigen::Vector3d same = WhiteBalanceCast(4500, 4500);
  EXPECT_NEAR(same.x(), 1, 1e-9);
  EXPECT_NEAR(same.z(), 1, 1e-9);
  // 6504 K is the render's white, as near as the Planckian locus comes to D65.
  Eigen::Vector3d daylight = WhiteBalanceCast(6504, 6504);
  EXPECT_NEAR(daylight.x(), 1, 1e-9);
  // Tungsten under daylight white balance: strongly orange.
  Eigen::Vector3d tungsten = WhiteBalanceCast(3200, 6504);
  EXPECT_GT(tungsten.x(), 1.3);
  EXPECT_LT(tungsten.z(), 0.6);
  // The default: a small warm cast.
  DslrSensorOptions o;
  Eigen::Vector3d cast = WhiteBalanceCast(o.light_temperature_k, o.white_balance_k);
  std::printf("default white-balance cast (R, G, B): %.3f %.3f %.3f\n", cast.x(), cast.y(), cast.z());
  EXPECT_GT(cast.x(), 1.02);
  EXPECT_LT(cast.x(), 1.15);
  EXPECT_LT(cast.z(), 0.98);
  EXPECT_GT(cast.z(), 0.8);
}

// A flat linear colour, with or without depth.
Frame Flat(int w, int h, float level, float z_m) {
  Frame f;
  f.width = w;
  f.height = h;
  f.color.assign(size_t(w) * h, Eigen::Vector3f::Constant(level));
  if (z_m > 0) f.z_m.assign(size_t(w) * h, z_m);
  return f;
}

// Standard deviation of the green channel, in linear units (the tone curve undone).
double LinearSd(const ColorImage& img) {
  double sum = 0, sum2 = 0;
  const size_t n = size_t(img.width) * img.height;
  for (size_t i = 0; i < n; ++i) {
    double lin = std::pow(img.rgb[3 * i + 1] / 255.0, 2.2);
    sum += lin;
    sum2 += lin * lin;
  }
  return std::sqrt(std::max(0.0, sum2 / n - std::pow(sum / n, 2)));
}

TEST(DslrNoise, ShotNoiseGrowsWithTheSignalAndAllNoiseWithIso) {
  DslrSensorOptions o;
  o.in_focus_sigma_px = 0;
  o.exposure = 1;
  o.light_temperature_k = o.white_balance_k = 6504;
  auto sd = [&](double iso, float level) {
    DslrSensorOptions s = o;
    s.iso = iso;
    std::mt19937_64 rng(3);
    return LinearSd(DevelopDslr(Flat(400, 300, level, 0), s, rng));
  };
  // At ISO 1600 the saturation level is 1250 electrons: 125 and 500 e- with 8 e- read noise.
  const double low = sd(1600, 0.1f), high = sd(1600, 0.4f);
  EXPECT_NEAR(high / low, std::sqrt((500 + 64.0) / (125 + 64.0)), 0.15);
  EXPECT_NEAR(low, std::sqrt(125 + 64.0) / 1250, 0.15 * std::sqrt(125 + 64.0) / 1250);
  // Sixteen times the ISO: 2000 e- at ISO 100, so sqrt(16) times the shot noise and more of the read noise.
  const double base = sd(100, 0.1f);
  EXPECT_NEAR(low / base, (std::sqrt(125 + 64.0) / 1250) / (std::sqrt(2000 + 64.0) / 20000), 0.5);
}

// 10-90 % width of a vertical dark-to-light edge in the middle of a developed frame, pixels.
double EdgeWidthPx(float z_m, const DslrSensorOptions& o) {
  Frame f = Flat(200, 200, 0.05f, z_m);
  for (int v = 0; v < 200; ++v)
    for (int u = 100; u < 200; ++u) f.color[f.Index(u, v)] = Eigen::Vector3f::Constant(0.5f);
  std::mt19937_64 rng(1);
  ColorImage img = DevelopDslr(f, o, rng);
  std::vector<double> profile(200, 0);
  for (int v = 0; v < 200; ++v)
    for (int u = 0; u < 200; ++u) profile[size_t(u)] += std::pow(img.rgb[3 * (size_t(v) * 200 + u) + 1] / 255.0, 2.2) / 200;
  const double lo = profile[50], hi = profile[150];
  auto crossing = [&](double frac) {
    double t = lo + frac * (hi - lo);
    for (int u = 51; u < 150; ++u)
      if (profile[size_t(u)] >= t) return u - 1 + (t - profile[size_t(u - 1)]) / (profile[size_t(u)] - profile[size_t(u - 1)]);
    return 150.0;
  };
  return crossing(0.9) - crossing(0.1);
}

TEST(DslrLens, InFocusIsSharpAndTheBackdropIsBlurredByItsCircleOfConfusion) {
  DslrSensorOptions o;
  o.light_temperature_k = o.white_balance_k = 6504;
  // A Gaussian's 10-90 % edge width is 2.56 sigma.
  const double focus = EdgeWidthPx(float(o.focus_distance_m), o);
  EXPECT_NEAR(focus, 2.56 * o.in_focus_sigma_px, 0.4);
  // The backdrop 3.7 m away: CoC 20^2 / (8 * 1080) mm * 2.6 / 3.7 = 32.5 um = 6.9 px, sigma 1.7 px with the MTF.
  const double coc_px = 0.02 * 0.02 / (8 * (1.1 - 0.02)) * (3.7 - 1.1) / 3.7 / 4.69e-6;
  const double backdrop = EdgeWidthPx(3.7f, o);
  EXPECT_NEAR(backdrop, 2.56 * std::hypot(coc_px / 4, o.in_focus_sigma_px), 0.6);
  // Open the lens up and it blurs more; with no depth everything is in focus.
  DslrSensorOptions open = o;
  open.f_number = 2.8;
  EXPECT_GT(EdgeWidthPx(3.7f, open), 2 * backdrop);
  EXPECT_NEAR(EdgeWidthPx(0, o), focus, 0.2);
  std::printf("DSLR 10-90 %% edge width: in focus %.2f px, backdrop at f/8 %.2f px, at f/2.8 %.2f px\n", focus, backdrop, EdgeWidthPx(3.7f, open));
}

}  // namespace
}  // namespace hair::sim
