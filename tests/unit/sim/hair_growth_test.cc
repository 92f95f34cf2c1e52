#include "common/sim/hair_growth.h"

#include <gtest/gtest.h>

#include <random>

namespace hair::sim {
namespace {

TEST(PlaceHairOptions, DefaultsAreValid) {
  EXPECT_TRUE(PlaceHairOptions{}.Validate().ok());
  PlaceHairOptions o;
  o.wisp_radius_m = o.fibre_radius_m / 2;
  EXPECT_NE(o.Validate().message().find("fibre_radius_m <= wisp_radius_m"), std::string::npos);
  o = {};
  o.scale_to_m = 0;
  EXPECT_FALSE(o.Validate().ok());
}

double Length(const Strand& s) {
  double l = 0;
  for (size_t i = 1; i < s.points.size(); ++i) l += (Eigen::Vector3f(s.points[i].data()) - Eigen::Vector3f(s.points[i - 1].data())).norm();
  return l;
}

// Mean turning angle per step: straight hair turns little, curly hair a lot.
double MeanTurnDeg(const HairModel& h) {
  double sum = 0;
  size_t n = 0;
  for (const auto& s : h.strands)
    for (size_t i = 2; i < s.points.size(); ++i) {
      Eigen::Vector3f a = Eigen::Vector3f(s.points[i - 1].data()) - Eigen::Vector3f(s.points[i - 2].data());
      Eigen::Vector3f b = Eigen::Vector3f(s.points[i].data()) - Eigen::Vector3f(s.points[i - 1].data());
      sum += std::acos(std::clamp(double(a.normalized().dot(b.normalized())), -1.0, 1.0)) * 180 / M_PI;
      ++n;
    }
  return sum / n;
}

TEST(HairGrowth, DefaultsAreValid) {
  EXPECT_TRUE(HairOptions{}.Validate().ok());
  EXPECT_TRUE(HeadOptions{}.Validate().ok());
}

TEST(ClumpOptions, DefaultsAreValid) { EXPECT_TRUE(ClumpOptions{}.Validate().ok()); }

TEST(ClumpOptions, BadValuesAreRejectedWithTheirName) {
  auto message = [](auto edit) {
    HairOptions o;
    edit(o);
    return o.Validate().message();
  };
  EXPECT_NE(message([](HairOptions& o) { o.strands_per_guide = 0; }).find("strands_per_guide must be 1..10000"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.clump_radius_m = 0.0001; }).find("clump_radius_m"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.clump_tip = 1.5; }).find("clump_tip must be 0..1"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.clump_exponent = 0; }).find("clump_exponent"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.frizz_m = -1; }).find("frizz_m"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.flyaway_fraction = 2; }).find("flyaway_fraction"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.flyaway_m = 1; }).find("flyaway_m"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.length_variation = 0.9; }).find("length_variation"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.brightness_sigma = -0.1; }).find("brightness_sigma"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.clumps.hue_sigma = 1; }).find("hue_sigma"), std::string::npos);
  EXPECT_NE(message([](HairOptions& o) { o.color.x() = 2; }).find("color"), std::string::npos);
  PlaceHairOptions p;
  p.children_per_guide = -1;
  EXPECT_NE(p.Validate().message().find("children_per_guide must be 0..10000"), std::string::npos);
  p = {};
  p.clumps.clump_tip = -0.5;
  EXPECT_NE(p.Validate().message().find("clump_tip"), std::string::npos);
}

Eigen::Vector3d P(const Strand& s, size_t i) { return Eigen::Vector3f(s.points[i].data()).cast<double>(); }

double DistanceToPolyline(const Eigen::Vector3d& p, const Strand& s) {
  double best = 1e9;
  for (size_t i = 1; i < s.points.size(); ++i) {
    Eigen::Vector3d a = P(s, i - 1), ab = P(s, i) - a;
    double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

Eigen::Vector3d Tangent(const Strand& s, size_t i) { return (P(s, std::min(i + 1, s.points.size() - 1)) - P(s, i - 1)).normalized(); }

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI; }

int NumGuides(const HairModel& h) { return int(std::count(h.guide.begin(), h.guide.end(), -1)); }

TEST(HairClumps, GuidesComeFirstAndTheCountIsTheRequestedTotal) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 2010;
  o.strands_per_guide = 20;  // ceil(2010 / 20) = 101 guides
  auto hair = GrowHair(*head, o);
  ASSERT_TRUE(hair.ok()) << hair.status().ToString();
  const size_t n = hair->strands.size();
  ASSERT_EQ(n, 2010u);
  ASSERT_EQ(hair->guide.size(), n);
  ASSERT_EQ(hair->clump.size(), n);
  ASSERT_EQ(hair->strand_albedo.size(), n);
  EXPECT_EQ(NumGuides(*hair), 101);
  std::vector<int> children(101, 0);
  for (size_t i = 0; i < n; ++i) {
    if (i < 101) {
      EXPECT_EQ(hair->guide[i], -1);
      EXPECT_EQ(hair->clump[i], int(i));
      continue;
    }
    ASSERT_GE(hair->guide[i], 0);
    ASSERT_LT(hair->guide[i], 101);
    EXPECT_EQ(hair->clump[i], hair->guide[i]);
    ++children[size_t(hair->guide[i])];
  }
  // Roots are uniform on the scalp and join the nearest guide: every guide has a clump.
  EXPECT_GT(*std::min_element(children.begin(), children.end()), 0);
  // One strand per guide is a head of guides only.
  o.strands_per_guide = 1;
  o.num_strands = 300;
  auto guides = GrowHair(*head, o);
  ASSERT_TRUE(guides.ok());
  EXPECT_EQ(NumGuides(*guides), 300);
}

TEST(HairClumps, TheSameSeedGrowsTheSameHead) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 600;
  o.style = HairStyle::kWavy;
  o.clumps.flyaway_fraction = 0.05;
  auto a = GrowHair(*head, o), b = GrowHair(*head, o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->strands.size(), b->strands.size());
  for (size_t i = 0; i < a->strands.size(); ++i) ASSERT_EQ(a->strands[i].points, b->strands[i].points) << i;
  EXPECT_EQ(a->guide, b->guide);
  EXPECT_EQ(a->strand_albedo, b->strand_albedo);
  o.seed = 7;
  auto c = GrowHair(*head, o);
  EXPECT_NE(a->strands.back().points, c->strands.back().points);
  EXPECT_NE(a->guide, c->guide);
}

// The last point a child shares with its guide: child points lie at the guide's arc lengths, so
// index k of both is the same distance from the root.
size_t LastShared(const Strand& a, const Strand& b) { return std::min(a.points.size(), b.points.size()) - 1; }

// Clumping: near the tip a child lies on its own guide, far closer than to any other guide.
TEST(HairClumps, ChildTipsGatherOnTheirGuide) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 3000;
  o.strands_per_guide = 30;  // 100 guides, ~2 cm apart
  o.clumps.clump_radius_m = 0.03;
  o.clumps.flyaway_fraction = 0;
  auto hair = GrowHair(*head, o);
  ASSERT_TRUE(hair.ok()) << hair.status().ToString();
  const int guides = NumGuides(*hair);
  ASSERT_EQ(guides, 100);
  double own_sum = 0, other_sum = 0, root_sum = 0;
  int closer = 0, n = 0;
  for (size_t i = size_t(guides); i < hair->strands.size(); i += 3) {
    const Strand& c = hair->strands[i];
    const Strand& g = hair->strands[size_t(hair->guide[i])];
    const size_t k = LastShared(c, g);
    const double own = (P(c, k) - P(g, k)).norm();
    double other = 1e9;  // the nearest other guide at the same arc length
    for (int j = 0; j < guides; ++j) {
      const Strand& h = hair->strands[size_t(j)];
      if (j != hair->guide[i] && h.points.size() > k) other = std::min(other, (P(c, k) - P(h, k)).norm());
    }
    own_sum += own;
    other_sum += other;
    root_sum += (P(c, 0) - P(g, 0)).norm();
    closer += own < other;
    ++n;
  }
  const double own = own_sum / n, other = other_sum / n, root = root_sum / n;
  std::printf("root offset %.2f mm, tip to own guide %.2f mm, to nearest other %.2f mm, closer %.3f\n", 1e3 * root, 1e3 * own, 1e3 * other,
              double(closer) / n);
  // Roots spread over the clump; the tip is pulled 80 % of the way back to the guide.
  EXPECT_GT(root, 0.005);
  EXPECT_LT(root, o.clumps.clump_radius_m);
  EXPECT_LT(own, 0.35 * root);
  EXPECT_LT(own, 0.3 * other);
  EXPECT_GT(closer, 0.9 * n);
  // Without the clump profile the tips stay as far apart as the roots.
  o.clumps.clump_tip = 0;
  auto loose = GrowHair(*head, o);
  double loose_sum = 0;
  int m = 0;
  for (size_t i = size_t(guides); i < loose->strands.size(); i += 3, ++m) {
    const Strand& c = loose->strands[i];
    const Strand& g = loose->strands[size_t(loose->guide[i])];
    loose_sum += (P(c, LastShared(c, g)) - P(g, LastShared(c, g))).norm();
  }
  EXPECT_GT(loose_sum / m, 2.5 * own);
}

// The crosshatch cure: a wavy child runs parallel to its guide (same phase), not across it.
TEST(HairClumps, WavyChildrenRunParallelToTheirGuide) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 1500;
  o.style = HairStyle::kWavy;
  o.clumps.flyaway_fraction = 0;
  auto hair = GrowHair(*head, o);
  ASSERT_TRUE(hair.ok()) << hair.status().ToString();
  const int guides = NumGuides(*hair);
  std::mt19937_64 rng(3);
  double own_sum = 0, other_sum = 0;
  size_t n = 0;
  for (size_t i = size_t(guides); i < hair->strands.size(); ++i) {
    const Strand& c = hair->strands[i];
    const Strand& g = hair->strands[size_t(hair->guide[i])];
    // A guide of another clump, for comparison: strands that wave on their own.
    const Strand& r = hair->strands[size_t((hair->guide[i] + 1 + int(rng() % size_t(guides - 1))) % guides)];
    const size_t len = std::min({c.points.size(), g.points.size(), r.points.size()}) - 1;
    for (size_t k = 8; k < len; ++k) {  // past the first 2 cm where waves ramp up
      own_sum += AngleDeg(Tangent(c, k), Tangent(g, k));
      other_sum += AngleDeg(Tangent(c, k), Tangent(r, k));
      ++n;
    }
  }
  const double own = own_sum / double(n), other = other_sum / double(n);
  std::printf("tangent angle to own guide %.1f deg, to another clump's guide %.1f deg\n", own, other);
  EXPECT_LT(own, 6.0) << "child vs own guide";
  EXPECT_GT(other, 2.5 * own) << "child vs another clump's guide";
}

TEST(HairClumps, FlyawaysLeaveTheClumpInTheRequestedFraction) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 4000;
  o.strands_per_guide = 40;
  o.clumps.clump_radius_m = 0.03;
  o.clumps.frizz_m = 0;
  auto fraction_astray = [&](double flyaways) {
    o.clumps.flyaway_fraction = flyaways;
    auto hair = GrowHair(*head, o);
    EXPECT_TRUE(hair.ok());
    const int guides = NumGuides(*hair);
    int astray = 0;
    for (size_t i = size_t(guides); i < hair->strands.size(); ++i) {
      const Strand& c = hair->strands[i];
      // A clumped tip is within 20 % of the 3 cm radius of its guide, 6 mm; a flyaway drifts 12..37 mm.
      const Strand& g = hair->strands[size_t(hair->guide[i])];
      astray += (P(c, LastShared(c, g)) - P(g, LastShared(c, g))).norm() > 0.008;
    }
    const double f = double(astray) / double(hair->strands.size() - size_t(guides));
    std::printf("flyaway_fraction %.2f: %.4f of children leave the clump\n", flyaways, f);
    return f;
  };
  EXPECT_LT(fraction_astray(0.0), 0.003);
  EXPECT_NEAR(fraction_astray(0.1), 0.1, 0.025);
}

TEST(HairClumps, LengthAndColourVaryPerStrand) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 2000;
  o.clumps.flyaway_fraction = 0;
  o.clumps.frizz_m = 0;
  auto hair = GrowHair(*head, o);
  ASSERT_TRUE(hair.ok());
  const int guides = NumGuides(*hair);
  std::vector<double> ratios;
  double sum = 0, sum2 = 0, tilt2 = 0;
  for (size_t i = 0; i < hair->strands.size(); ++i) {
    if (i >= size_t(guides)) ratios.push_back(Length(hair->strands[i]) / Length(hair->strands[size_t(hair->guide[i])]));
    const Eigen::Vector3d a = hair->strand_albedo[i].cast<double>();
    ASSERT_GE(a.minCoeff(), 0.0);
    ASSERT_LE(a.maxCoeff(), 1.0);
    double b = std::log(a.y() / o.color.y());
    sum += b;
    sum2 += b * b;
    double t = std::log((a.x() / o.color.x()) / (a.z() / o.color.z())) / 2;  // the hue tilt
    tilt2 += t * t;
  }
  // A child is its guide's length x (1 +- 0.1), uniform (sd 0.058); collision and the pull into
  // the clump change it a little.
  std::sort(ratios.begin(), ratios.end());
  const double p5 = ratios[ratios.size() / 20], p95 = ratios[ratios.size() * 19 / 20];
  std::printf("child/guide length p5 %.3f p95 %.3f; log brightness sd %.3f\n", p5, p95,
              std::sqrt(sum2 / double(hair->strands.size()) - std::pow(sum / double(hair->strands.size()), 2)));
  EXPECT_NEAR(p5, 0.91, 0.02);
  EXPECT_NEAR(p95, 1.09, 0.02);
  const double n = double(hair->strands.size());
  const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sigma, o.clumps.brightness_sigma, 0.02);
  EXPECT_NEAR(std::sqrt(tilt2 / n), o.clumps.hue_sigma, 0.01);
}

TEST(HairGrowth, StrandsGrowFromTheScalpWithTheRequestedLengthAndStayOutsideTheHead) {
  auto head = MakeHead({});
  ASSERT_TRUE(head.ok());
  HairOptions o;
  o.num_strands = 500;
  o.clumps.flyaway_fraction = 0;  // flyaways drift off and grow longer; HairClumps tests them
  // 100 guides, clumps ~3 cm across: with only 25 (the default 20 a clump) children are moved up
  // to 6 cm from their guide, and pushing them out of the head stretches some past the bound.
  o.strands_per_guide = 5;
  auto hair = GrowHair(*head, o);
  ASSERT_TRUE(hair.ok());
  ASSERT_EQ(hair->strands.size(), 500u);
  int on_scalp = 0;
  for (const auto& s : hair->strands) {
    Eigen::Vector3d root(s.points[0][0], s.points[0][1], s.points[0][2]);
    Eigen::Vector3d q = (root - head->centre_m).cwiseQuotient(head->semi_axes_m);
    // Roots lie on the tessellated ellipsoid (within its chord error) inside the scalp region.
    EXPECT_NEAR(q.norm(), 1.0, 0.01);
    on_scalp += IsScalp(q);
    // Strand lengths are the mean +-20 %, plus what curl and collision add.
    EXPECT_GT(Length(s), 0.75 * o.length_m);
    EXPECT_LT(Length(s), 1.3 * o.length_m);
    for (size_t i = 1; i < s.points.size(); ++i) {
      Eigen::Vector3d p(s.points[i][0], s.points[i][1], s.points[i][2]);
      EXPECT_GE((p - head->centre_m).cwiseQuotient(head->semi_axes_m).norm(), 0.999);
    }
  }
  // Roots come from scalp triangles; a few on triangles that straddle the hairline fall just outside it.
  EXPECT_GE(on_scalp, 490);
  // Gravity: tips hang below roots on average.
  double dy = 0;
  for (const auto& s : hair->strands) dy += s.points.back()[1] - s.points.front()[1];
  EXPECT_LT(dy / 500, -0.05);
}

TEST(HairGrowth, StylesDifferAndSeedsRepeat) {
  auto head = MakeHead({});
  HairOptions o;
  o.num_strands = 200;
  auto straight = GrowHair(*head, o);
  o.style = HairStyle::kCurly;
  auto curly = GrowHair(*head, o);
  auto curly_again = GrowHair(*head, o);
  EXPECT_GT(MeanTurnDeg(*curly), 3 * MeanTurnDeg(*straight));
  EXPECT_EQ(curly->strands[17].points, curly_again->strands[17].points);
  o.seed = 2;
  auto other = GrowHair(*head, o);
  EXPECT_NE(curly->strands[17].points, other->strands[17].points);
}

TEST(HairGrowth, LoadedStrandsAreFittedToTheScalp) {
  auto head = MakeHead({});
  // A cap of strands on a 100 mm sphere, in millimetres, off-centre.
  std::vector<Strand> strands;
  for (int i = 0; i < 60; ++i) {
    double th = 0.9 * i / 60.0, ph = 0.3 * i;
    Eigen::Vector3d n(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
    Strand s;
    for (int k = 0; k < 10; ++k) {
      Eigen::Vector3d p = Eigen::Vector3d(500, 300, 200) + 100.0 * n + Eigen::Vector3d(0, -8.0 * k, 0);
      s.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    }
    strands.push_back(s);
  }
  PlaceHairOptions o;
  o.scale_to_m = 0.001;
  o.children_per_guide = 10;
  auto placed = PlaceHair(*head, strands, o);
  ASSERT_TRUE(placed.ok()) << placed.status().ToString();
  // The 60 loaded strands are the guides, first and in order; each brings 10 children.
  ASSERT_EQ(placed->strands.size(), 60u * 11);
  ASSERT_EQ(placed->guide.size(), placed->strands.size());
  for (size_t i = 0; i < placed->strands.size(); ++i) {
    const auto& s = placed->strands[i];
    Eigen::Vector3d root(s.points[0][0], s.points[0][1], s.points[0][2]);
    EXPECT_NEAR((root - head->centre_m).cwiseQuotient(head->semi_axes_m).norm(), 1.0, 0.05);
    if (i < 60) {
      EXPECT_EQ(placed->guide[i], -1);
      EXPECT_EQ(s.points.size(), 10u);
    } else {
      EXPECT_GE(placed->guide[i], 0);
      EXPECT_LT(placed->guide[i], 60);
    }
  }
  EXPECT_FALSE(PlaceHair(*head, {}, o).ok());
  // More strands than a model may hold.
  o.children_per_guide = 5000;
  EXPECT_NE(PlaceHair(*head, strands, o).status().message().find("allowed"), std::string::npos);
}

}  // namespace
}  // namespace hair::sim
