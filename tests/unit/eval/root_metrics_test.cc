#include "server/eval/root_metrics.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

// Two true strands, 8 cm long, straight out of a sphere head of radius 0.1 m: at the top and at the front.
std::vector<Strand> Truth() {
  std::vector<Strand> t(2);
  for (int k = 0; k <= 80; ++k) {
    t[0].points.push_back({0.0f, 0.1f + 0.001f * k, 0.0f});
    t[1].points.push_back({0.0f, 0.0f, 0.1f + 0.001f * k});  // out of the front
  }
  return t;
}

Strand Segment(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  Strand s;
  for (int k = 0; k <= 20; ++k) {
    const float f = float(k) / 20;
    s.points.push_back({a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])});
  }
  return s;
}

TEST(RootMetricsOptionsTest, DefaultsAreValid) { EXPECT_TRUE(RootMetricsOptions().Validate().ok()); }

TEST(ScoreRootsTest, TellsTrueRootsFromPiecesAndReversedStrands) {
  TruthHead head;
  head.semi_axes_m = Eigen::Vector3d::Constant(0.1);
  const std::vector<Strand> estimate{
      Segment({0, 0.101f, 0}, {0, 0.14f, 0}),   // a true root, 1 mm off the scalp
      Segment({0, 0.13f, 0}, {0, 0.17f, 0}),    // a piece starting 3 cm up its strand
      Segment({0, 0, 0.17f}, {0, 0, 0.1005f}),  // traced tip to root: its "root" is up the strand, its tip the true root
  };
  auto r = ScoreRoots({}, estimate, Truth(), head);
  ASSERT_TRUE(r.ok());
  const RootMetricsSummary& s = r->summary;
  EXPECT_EQ(s.strands, 3u);
  EXPECT_EQ(s.on_scalp, 1u);
  EXPECT_NEAR(r->distance_m[0], 0.001, 1e-6);
  EXPECT_NEAR(r->distance_m[1], 0.03, 1e-6);
  EXPECT_EQ(s.matched, 3u);
  EXPECT_EQ(s.true_roots, 1u);
  EXPECT_NEAR(r->root_arc_m[1], 0.03, 1.5e-3);
  EXPECT_EQ(s.reversed, 1u);
  EXPECT_EQ(s.tip_at_true_root, 1u);
  EXPECT_NEAR(s.truth_root_p95_abs_mm, 0, 1e-3);
}

TEST(DropRootArcTest, CutsTheExtrapolatedPart) {
  const Strand s = Segment({0, 0, 0}, {0, 0.02f, 0});  // 1 mm steps
  const Strand cut = DropRootArc(s, 0.0055);
  ASSERT_FALSE(cut.points.empty());
  EXPECT_NEAR(cut.points.front()[1], 0.0055, 1e-6);
  EXPECT_EQ(cut.points.back(), s.points.back());
  EXPECT_EQ(DropRootArc(s, 0).points, s.points);
  EXPECT_TRUE(DropRootArc(s, 0.03).points.empty());
}

}  // namespace
}  // namespace hair::eval
