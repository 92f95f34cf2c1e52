#include "server/eval/strand_metrics.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

// Straight strands 5 cm long, 1 cm apart, in the x-y plane, pointing down -y.
std::vector<Strand> Comb(double shift_z = 0) {
  std::vector<Strand> out;
  for (int i = 0; i < 10; ++i) {
    Strand s;
    for (int k = 0; k <= 25; ++k) s.points.push_back({float(0.01 * i), float(-0.002 * k), float(shift_z)});
    out.push_back(s);
  }
  return out;
}

TEST(StrandMetrics, DefaultsAreValid) { EXPECT_TRUE(StrandMetricsOptions{}.Validate().ok()); }

TEST(StrandMetrics, IdenticalStrandsScoreOne) {
  auto r = CompareStrands({}, Comb(), Comb());
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->scores.size(), 3u);
  for (const auto& s : r->scores) {
    EXPECT_DOUBLE_EQ(s.precision, 1.0);
    EXPECT_DOUBLE_EQ(s.recall, 1.0);
    EXPECT_DOUBLE_EQ(s.f1, 1.0);
  }
}

TEST(StrandMetrics, ThreeMillimetreShiftFailsAtTwoAndPassesAtFour) {
  auto r = CompareStrands({}, Comb(0.003), Comb());
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->scores[0].f1, 0.0);  // (2 mm, 20 deg)
  EXPECT_DOUBLE_EQ(r->scores[2].f1, 1.0);  // (4 mm, 40 deg)
}

TEST(StrandMetrics, OrientationIsUnsigned) {
  auto reversed = Comb();
  for (auto& s : reversed) std::reverse(s.points.begin(), s.points.end());
  auto r = CompareStrands({}, reversed, Comb());
  ASSERT_TRUE(r.ok());
  for (const auto& s : r->scores) EXPECT_DOUBLE_EQ(s.f1, 1.0);
}

TEST(StrandMetrics, CrossingStrandsFailTheAngleTest) {
  // Same points, tangents at 90 degrees: close enough, wrong direction.
  std::vector<Strand> across;
  for (int k = 0; k <= 25; ++k) {
    Strand s;
    for (int i = 0; i <= 90; ++i) s.points.push_back({float(0.001 * i), float(-0.002 * k), 0.f});
    across.push_back(s);
  }
  auto r = CompareStrands({}, across, Comb());
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->scores[2].precision, 0.05);
}

TEST(StrandMetrics, HalfTheStrandsGiveHalfTheRecall) {
  auto all = Comb();
  std::vector<Strand> half(all.begin(), all.begin() + 5);
  auto r = CompareStrands({}, half, all);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->scores[1].precision, 1.0);
  EXPECT_NEAR(r->scores[1].recall, 0.5, 1e-9);
  EXPECT_NEAR(r->scores[1].f1, 2 * 0.5 / 1.5, 1e-9);
  auto none = CompareStrands({}, {}, all);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->scores[0].f1, 0.0);
}

TEST(StrandMetrics, ResamplingKeepsLengthAndSpacing) {
  Strand s;
  s.points = {{0, 0, 0}, {0.0105f, 0, 0}};
  Strand r = ResampleStrand(s, 0.001);
  ASSERT_EQ(r.points.size(), 12u);  // 0, 1, ..., 10 mm and the end at 10.5 mm
  EXPECT_NEAR(r.points[10][0], 0.010, 1e-6);
  EXPECT_NEAR(r.points.back()[0], 0.0105, 1e-6);
}

}  // namespace
}  // namespace hair::eval
