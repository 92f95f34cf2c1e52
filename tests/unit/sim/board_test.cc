#include "common/sim/board.h"

#include <gtest/gtest.h>

namespace hair::sim {
namespace {

TEST(Board, DefaultsAreValid) { EXPECT_TRUE(BoardOptions{}.Validate().ok()); }

TEST(Board, CornersAndPatternFollowOpenCvConventions) {
  Board b;
  auto c = b.CornersInBoard();
  ASSERT_EQ(c.size(), 54u);
  EXPECT_EQ(c[1], Eigen::Vector3d(0.04, 0, 0));  // x runs fastest
  EXPECT_EQ(c[9], Eigen::Vector3d(0, 0.04, 0));
  // Every inner corner is a junction of two black and two white squares.
  const double e = 1e-4;
  for (const auto& p : c) {
    double s = b.Albedo(p.x() + e, p.y() + e) + b.Albedo(p.x() - e, p.y() - e);
    double t = b.Albedo(p.x() + e, p.y() - e) + b.Albedo(p.x() - e, p.y() + e);
    EXPECT_TRUE((s == 0 && t == 2) || (s == 2 && t == 0));
  }
  // The margin is white; off the board is nothing.
  EXPECT_EQ(b.Albedo(-0.04 - 0.01, 0.1), 1.0);
  EXPECT_EQ(b.Albedo(1.0, 0.1), 0.0);
}

TEST(Board, SymmetricPatternsAreRefused) {
  BoardOptions o;
  o.cols = 8;
  o.rows = 6;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace hair::sim
