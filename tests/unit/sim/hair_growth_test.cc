#include "common/sim/hair_growth.h"

#include <gtest/gtest.h>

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

TEST(HairGrowth, StrandsGrowFromTheScalpWithTheRequestedLengthAndStayOutsideTheHead) {
  auto head = MakeHead({});
  ASSERT_TRUE(head.ok());
  HairOptions o;
  o.num_strands = 500;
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
  auto placed = PlaceHair(*head, strands, o);
  ASSERT_TRUE(placed.ok());
  for (const auto& s : placed->strands) {
    Eigen::Vector3d root(s.points[0][0], s.points[0][1], s.points[0][2]);
    EXPECT_NEAR((root - head->centre_m).cwiseQuotient(head->semi_axes_m).norm(), 1.0, 0.05);
  }
  EXPECT_FALSE(PlaceHair(*head, {}, o).ok());
}

}  // namespace
}  // namespace hair::sim
