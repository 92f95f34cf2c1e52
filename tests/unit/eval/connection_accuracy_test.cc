#include "server/eval/connection_accuracy.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

// A vertical true strand at x, from y = 0 down to y = -0.2, one point per mm.
Strand Vertical(double x, double y_top = 0, double y_bottom = -0.2) {
  Strand s;
  for (double y = y_top; y >= y_bottom - 1e-9; y -= 0.001) s.points.push_back({float(x), float(y), 0.f});
  return s;
}

TEST(ConnectionAccuracyOptionsTest, DefaultsAreValid) { EXPECT_TRUE(ConnectionAccuracyOptions().Validate().ok()); }

TEST(ConnectionAccuracyOptionsTest, Validate) {
  ConnectionAccuracyOptions o;
  o.assign_distance_m = 0;
  EXPECT_NE(o.Validate().message().find("assign_distance_m"), std::string::npos);
  o = ConnectionAccuracyOptions();
  o.min_assigned_share = 1.5;
  EXPECT_FALSE(o.Validate().ok());
}

// Two true strands 20 mm apart. Strand A is cut in three (pieces 0, 1, 2 from the top), strand B
// in two (3, 4); piece 5 lies nowhere near either. Made: 0->1 (right), 1->3 (wrong), 3->4 (right),
// 2->5 (wrong: 5 belongs to none). Should: (0,1), (1,2), (3,4); missed: (1,2).
TEST(ConnectionAccuracyTest, CountsOnAConstructedCase) {
  const std::vector<Strand> truth{Vertical(0), Vertical(0.02)};
  const std::vector<Strand> pieces{Vertical(0.0005, 0, -0.05),   Vertical(0, -0.06, -0.12),     Vertical(0, -0.13, -0.2),
                                   Vertical(0.02, -0.01, -0.09), Vertical(0.0205, -0.1, -0.19), Vertical(0.05, 0, -0.1)};
  std::vector<std::pair<int, int>> made{{0, 1}, {1, 3}, {3, 4}, {2, 5}};
  auto r = MeasureConnectionAccuracy(ConnectionAccuracyOptions(), pieces, made, truth);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->assignment, (std::vector<int>{0, 0, 0, 1, 1, -1}));
  EXPECT_EQ(r->pieces_assigned, 5u);
  EXPECT_EQ(r->made, 4u);
  EXPECT_EQ(r->right, 2u);
  EXPECT_DOUBLE_EQ(r->right_share, 0.5);
  EXPECT_EQ(r->should, 3u);
  EXPECT_EQ(r->missed, 1u);
  EXPECT_DOUBLE_EQ(r->missed_share, 1.0 / 3);
  // Pieces given out of order along their strand, and a connection written the other way round.
  const std::vector<Strand> shuffled{pieces[2], pieces[0], pieces[1]};
  auto s = MeasureConnectionAccuracy(ConnectionAccuracyOptions(), shuffled, {{2, 1}}, {truth[0]});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->should, 2u);  // (1, 2) and (2, 0) in the shuffled numbering
  EXPECT_EQ(s->missed, 1u);
  EXPECT_EQ(s->right, 1u);
}

TEST(ConnectionAccuracyTest, NothingMadeNothingToMake) {
  auto r = MeasureConnectionAccuracy(ConnectionAccuracyOptions(), {Vertical(0)}, {}, {Vertical(0)});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->made, 0u);
  EXPECT_EQ(r->should, 0u);
  EXPECT_EQ(r->right_share, 0);
  EXPECT_EQ(r->missed_share, 0);
}

TEST(ConnectionAccuracyTest, RejectsBadInput) {
  EXPECT_FALSE(MeasureConnectionAccuracy(ConnectionAccuracyOptions(), {Vertical(0)}, {{0, 1}}, {Vertical(0)}).ok());
  EXPECT_FALSE(MeasureConnectionAccuracy(ConnectionAccuracyOptions(), {Vertical(0)}, {}, {}).ok());
}

}  // namespace
}  // namespace hair::eval
