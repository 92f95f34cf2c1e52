#include "server/eval/annotation_synth.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hair::eval {
namespace {

Intrinsics MakeK(int w, int h, double f) {
  Intrinsics k;
  k.width = w, k.height = h, k.fx = f, k.fy = f, k.cx = w / 2.0, k.cy = h / 2.0;
  return k;
}

// One station whose depth, RGB and DSLR frames are the rig frame: a rig point (x, y, z) is DSLR
// pixel (2376 + 4200 x / z, 1584 + 4200 y / z).
RigCalibration OneStation() {
  RigCalibration rig;
  StationCalibration s;
  s.station_id = 1;
  s.depth = s.ir = MakeK(640, 480, 580);
  s.rgb = MakeK(640, 480, 525);
  s.dslr = MakeK(4752, 3168, 4200);
  rig.stations.push_back(s);
  return rig;
}

Eigen::Vector2d Pixel(const std::array<float, 3>& p) { return {2376 + 4200.0 * p[0] / p[2], 1584 + 4200.0 * p[1] / p[2]}; }

// A 10 x 10 grid of vertical strands 1 m in front, 2 cm apart, 100 points 2 mm apart, root at the
// top (y = -0.1 m): 836 px long in the photo. All visible.
struct Grid {
  std::vector<Strand> strands;
  StrandVisibility vis;
  Grid() {
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j) {
        Strand s;
        for (int k = 0; k < 100; ++k) s.points.push_back({-0.09f + 0.02f * float(i), -0.1f + 0.002f * float(k) + 0.0005f * float(j), 1.0f});
        strands.push_back(s);
      }
    for (const auto& s : strands) vis[1].push_back(std::vector<uint8_t>(s.points.size(), 1));
  }
};

TEST(AnnotationSynthOptions, DefaultsAreValid) { EXPECT_TRUE(AnnotationSynthOptions{}.Validate().ok()); }

TEST(AnnotationSynthOptions, RefusesNonPositiveSpacing) {
  AnnotationSynthOptions o;
  o.spacing_px = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.per_view = 0;
  EXPECT_FALSE(o.Validate().ok());
}

// Without noise every control point lies on its true strand's projection, root first, spaced
// spacing_px apart, and the source names the strand it came from.
TEST(SynthesizeAnnotations, TracesTrueStrandsRootToTip) {
  Grid g;
  AnnotationSynthOptions o;
  o.noise_px = 0;
  auto r = SynthesizeAnnotations(o, OneStation(), g.strands, g.vis, {}, "grid");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->summary.converged()) << r->summary.BriefReport();
  ASSERT_EQ(r->annotations.views.size(), 1u);
  const AnnotationView& v = r->annotations.views[0];
  EXPECT_EQ(r->annotations.session, "grid");
  EXPECT_EQ(v.station, 1);
  EXPECT_EQ(v.image, "station-1/dslr.jpg");
  EXPECT_EQ(v.width, 4752);
  ASSERT_EQ(v.strands.size(), 30u);
  ASSERT_EQ(r->sources.size(), 30u);
  std::set<int> used;
  for (size_t i = 0; i < v.strands.size(); ++i) {
    const auto& a = v.strands[i];
    const AnnotationSource& src = r->sources[i];
    EXPECT_EQ(src.id, a.id);
    EXPECT_TRUE(used.insert(src.true_strand).second) << "true strand " << src.true_strand << " annotated twice";
    EXPECT_EQ(src.first_point, 0);
    EXPECT_EQ(src.last_point, 99);
    const Strand& t = g.strands[size_t(src.true_strand)];
    // 836 px at 40 px: 21 steps and the tip (the last step 36 px).
    ASSERT_EQ(a.points_px.size(), 22u);
    const Eigen::Vector2d root = Pixel(t.points.front()), tip = Pixel(t.points.back());
    EXPECT_NEAR(a.points_px.front()[0], root.x(), 1e-6);
    EXPECT_NEAR(a.points_px.front()[1], root.y(), 1e-6);
    EXPECT_NEAR(a.points_px.back()[1], tip.y(), 1e-6);
    for (size_t k = 0; k < a.points_px.size(); ++k) {
      EXPECT_NEAR(a.points_px[k][0], root.x(), 1e-6);  // on the vertical line
      if (k > 0 && k + 1 < a.points_px.size()) {
        EXPECT_NEAR(a.points_px[k][1] - a.points_px[k - 1][1], 40.0, 1e-6);
      }
    }
  }
  EXPECT_TRUE(ValidateStrandAnnotations(r->annotations).ok());
}

// 70 long strands in one tight clump (midpoints under 60 px apart) and 30 shorter ones spread
// over the hair: an operator's 30 picks take a few of the clump, not 30 of its near-copies.
TEST(SynthesizeAnnotations, SpreadsPicksOverTheHair) {
  std::vector<Strand> strands;
  for (int m = 0; m < 70; ++m) {
    Strand s;
    for (int k = 0; k < 120; ++k) s.points.push_back({-0.05f + 0.0002f * float(m), -0.2f + 0.002f * float(k), 1.0f});
    strands.push_back(s);
  }
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j) {
      Strand s;
      for (int k = 0; k < 100; ++k) s.points.push_back({0.03f + 0.02f * float(i), -0.2f + 0.04f * float(j) + 0.002f * float(k), 1.0f});
      strands.push_back(s);
    }
  StrandVisibility vis;
  for (const auto& s : strands) vis[1].push_back(std::vector<uint8_t>(s.points.size(), 1));
  auto r = SynthesizeAnnotations({}, OneStation(), strands, vis, {}, "");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->sources.size(), 30u);
  int from_clump = 0;
  for (const auto& src : r->sources) from_clump += src.true_strand < 70;
  EXPECT_GE(from_clump, 1);
  EXPECT_LE(from_clump, 3);
  EXPECT_GT(r->summary.views[0].separation_px, 20.0);
  // Without the spread the longer clump strands take most picks.
  AnnotationSynthOptions o;
  o.spread_fraction = 0;
  auto lumped = SynthesizeAnnotations(o, OneStation(), strands, vis, {}, "");
  ASSERT_TRUE(lumped.ok());
  from_clump = 0;
  for (const auto& src : lumped->sources) from_clump += src.true_strand < 70;
  EXPECT_GT(from_clump, 15);
}

// One pick per clump: 10 clumps allow 10 strands, and the summary says the view fell short.
TEST(SynthesizeAnnotations, TakesOneStrandPerClump) {
  Grid g;
  std::vector<int> clump;
  for (int s = 0; s < 100; ++s) clump.push_back(s % 10);
  auto r = SynthesizeAnnotations({}, OneStation(), g.strands, g.vis, clump, "");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->sources.size(), 10u);
  EXPECT_EQ(r->summary.views[0].clumps, 10);
  EXPECT_EQ(r->summary.termination, Termination::kNoConvergence);
  std::set<int> seen;
  for (const auto& s : r->sources) EXPECT_TRUE(seen.insert(s.true_strand % 10).second);
}

// Runs shorter than min_length_px in the photo are not annotated; the visible part of a strand
// hidden at the root starts the annotation where it becomes visible.
TEST(SynthesizeAnnotations, AnnotatesOnlyLongVisibleRuns) {
  Grid g;
  for (size_t s = 0; s < 100; ++s) {
    auto& v = g.vis[1][s];
    if (s % 2) {
      std::fill(v.begin() + 17, v.end(), 0);  // 16 steps of 8.4 px: 134 px < 150
    } else {
      std::fill(v.begin(), v.begin() + 50, 0);  // the tip half, 412 px
    }
  }
  auto r = SynthesizeAnnotations({}, OneStation(), g.strands, g.vis, {}, "");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.views[0].candidates, 50);
  ASSERT_EQ(r->sources.size(), 30u);
  for (const auto& s : r->sources) {
    EXPECT_EQ(s.true_strand % 2, 0);
    EXPECT_EQ(s.first_point, 50);
    EXPECT_EQ(s.last_point, 99);
  }
}

// The noise is Gaussian of noise_px per axis: the RMS offset across the vertical strands.
TEST(SynthesizeAnnotations, AddsNoiseOfTheGivenSize) {
  Grid g;
  AnnotationSynthOptions o;
  o.noise_px = 2;
  o.per_view = 100;
  auto r = SynthesizeAnnotations(o, OneStation(), g.strands, g.vis, {}, "");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  double sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < r->sources.size(); ++i) {
    const double x = Pixel(g.strands[size_t(r->sources[i].true_strand)].points[0]).x();
    for (const auto& p : r->annotations.views[0].strands[i].points_px) sum2 += (p[0] - x) * (p[0] - x), ++n;
  }
  ASSERT_GT(n, 1000);
  EXPECT_NEAR(std::sqrt(sum2 / n), 2.0, 0.15);  // ~2200 samples: the RMS is good to ~3%
}

TEST(SynthesizeAnnotations, RefusesAStationTheRigLacks) {
  Grid g;
  g.vis[2] = g.vis[1];
  auto r = SynthesizeAnnotations({}, OneStation(), g.strands, g.vis, {}, "");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("station 2"), std::string::npos) << r.status().message();
  g.vis.erase(2);
  g.vis[1].pop_back();
  EXPECT_FALSE(SynthesizeAnnotations({}, OneStation(), g.strands, g.vis, {}, "").ok());
}

}  // namespace
}  // namespace hair::eval
