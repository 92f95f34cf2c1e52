#include "server/eval/visible_strands.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

std::vector<uint8_t> Bits(const std::string& s) {
  std::vector<uint8_t> v;
  for (char c : s) v.push_back(c == '1');
  return v;
}

Strand Line(int n, float x) {
  Strand s;
  for (int i = 0; i < n; ++i) s.points.push_back({x, 0.001f * float(i), 0});
  return s;
}

TEST(VisibleRuns, FindsRunsOfConsecutiveVisiblePoints) {
  const auto runs = VisibleRuns(Bits("0111001101000011"), 5, 2);
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0].strand, 5);
  EXPECT_EQ(runs[0].first, 1);
  EXPECT_EQ(runs[0].count, 3);
  EXPECT_EQ(runs[1].first, 6);
  EXPECT_EQ(runs[1].count, 2);
  EXPECT_EQ(runs[2].first, 14);  // the lone point at 9 is too short
  EXPECT_EQ(runs[2].count, 2);
  EXPECT_EQ(VisibleRuns(Bits("0111001101000011"), 5, 1).size(), 4u);
  EXPECT_TRUE(VisibleRuns(Bits("0000"), 0, 1).empty());
  EXPECT_EQ(VisibleRuns(Bits("1111"), 0, 4).size(), 1u);
}

TEST(VisibleRuns, BridgesShortHiddenGaps) {
  // Gaps of 2 and 1 hidden points are bridged with max_gap 2; the gap of 4 is not.
  const auto runs = VisibleRuns(Bits("1100101000011"), 0, 2, 2);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].first, 0);
  EXPECT_EQ(runs[0].count, 7);  // points 0..6, ending on a visible point
  EXPECT_EQ(runs[1].first, 11);
  EXPECT_EQ(runs[1].count, 2);
  EXPECT_EQ(VisibleRuns(Bits("1100101000011"), 0, 2, 0).size(), 2u);  // "11" and "11"; the lone ones dropped
}

TEST(VisibleTruthStrands, TakesTheUnionOverStationsAsStrands) {
  const std::vector<Strand> truth{Line(8, 0), Line(5, 1)};
  StrandVisibility vis;
  vis[1] = {Bits("11000000"), Bits("00001")};
  vis[3] = {Bits("01100011"), Bits("00000")};
  auto r = VisibleTruthStrands(truth, vis);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // Strand 0: union 11100011 -> runs [0, 3) and [6, 8); strand 1: a lone point, dropped.
  ASSERT_EQ(r->strands.size(), 2u);
  EXPECT_EQ(r->runs[0].strand, 0);
  EXPECT_EQ(r->runs[0].first, 0);
  EXPECT_EQ(r->runs[0].count, 3);
  EXPECT_EQ(r->runs[1].first, 6);
  ASSERT_EQ(r->strands[1].points.size(), 2u);
  EXPECT_FLOAT_EQ(r->strands[1].points[0][1], 0.006f);  // the true point 6, root side first
  EXPECT_EQ(r->truth_points, 13u);
  EXPECT_EQ(r->visible_points, 6u);
  EXPECT_EQ(r->dropped_points, 1u);
}

TEST(VisibleTruthStrands, RefusesVisibilityOfAnotherTruth) {
  const std::vector<Strand> truth{Line(8, 0), Line(5, 1)};
  StrandVisibility vis;
  vis[2] = {Bits("11000000")};
  auto r = VisibleTruthStrands(truth, vis);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("station 2"), std::string::npos) << r.status().message();
  vis[2] = {Bits("11000000"), Bits("0000")};
  r = VisibleTruthStrands(truth, vis);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("strand 1: 4 points, expected the truth's 5"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace hair::eval
