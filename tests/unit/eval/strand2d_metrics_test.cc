#include "server/eval/strand2d_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>

namespace hair::eval {
namespace {

using Eigen::Vector2d;

Polyline2d Line(Vector2d a, Vector2d b, int n) {
  Polyline2d l;
  for (int i = 0; i <= n; ++i) l.push_back(a + (b - a) * (double(i) / n));
  return l;
}

TEST(Strand2dMatchOptions, DefaultsAreValid) { EXPECT_TRUE(Strand2dMatchOptions{}.Validate().ok()); }

TEST(Strand2dMatchOptions, ValidateNamesTheField) {
  Strand2dMatchOptions o;
  o.max_distance_px = 0;
  EXPECT_NE(o.Validate().message().find("max_distance_px"), std::string::npos);
  o = {};
  o.max_angle_deg = 100;
  EXPECT_NE(o.Validate().message().find("max_angle_deg"), std::string::npos);
}

TEST(ScoreStrands2d, CountsPointsByDistanceAndTangent) {
  // The truth: one horizontal line with sparse points 12 px apart (densified to 2 px).
  const std::vector<Polyline2d> truth{Line({0, 0}, {120, 0}, 10)};
  std::vector<Polyline2d> traced{
      Line({10, 3}, {110, 3}, 50),    // 3 px off, parallel: matches
      Line({10, 8}, {110, 8}, 50),    // 8 px off: no
      Line({60, -40}, {60, 40}, 40),  // perpendicular: only its points near the line are near, and their tangent is wrong
  };
  auto s = ScoreStrands2d({}, traced, truth);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->points, 51u + 51u + 41u);
  EXPECT_EQ(s->matched, 51u);
  EXPECT_NEAR(s->precision, 51.0 / 143.0, 1e-12);
  // The truth between x = 5 and 115 (within 5 px of the first traced line's ends) is recalled.
  EXPECT_NEAR(s->recall, 110.0 / 120.0, 0.05);
  // Reversed (tip to root) the same points match: the angle is undirected.
  std::reverse(traced[0].begin(), traced[0].end());
  EXPECT_EQ(ScoreStrands2d({}, traced, truth)->matched, 51u);
  EXPECT_FALSE(ScoreStrands2d({}, traced, {}).ok());
}

TEST(ProjectVisibleStrands, KeepsRunsOfVisiblePoints) {
  Strand s;
  for (int i = 0; i < 6; ++i) s.points.push_back({float(i), 0.f, 1.f});
  auto project = [](const Eigen::Vector3d& p) -> std::optional<Vector2d> {
    if (p.x() == 4) return std::nullopt;  // behind the camera, say
    return Vector2d(100 * p.x() / p.z(), 0);
  };
  auto r = ProjectVisibleStrands({s}, {"110111"}, project);
  ASSERT_TRUE(r.ok());
  // Runs: points 0-1 (kept), point 3 alone (dropped: one point), point 5 alone (4 does not project).
  ASSERT_EQ(r->size(), 1u);
  ASSERT_EQ((*r)[0].size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0][1].x(), 100);
  EXPECT_FALSE(ProjectVisibleStrands({s}, {"11"}, project).ok());
  EXPECT_FALSE(ProjectVisibleStrands({s}, {}, project).ok());
}

}  // namespace
}  // namespace hair::eval
