#include "server/hair/roots.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/geometry/ellipsoid.h"
#include "server/hair/spline.h"

namespace hair::strands {
namespace {

const Ellipsoid kScalp{Eigen::Vector3d(0, 0.01, 0), Eigen::Vector3d(0.08, 0.1, 0.1)};

double Height(const Eigen::Vector3d& p) { return NearestOnEllipsoid(kScalp.centre_m, kScalp.semi_axes_m, p).signed_distance_m; }

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

TEST(RootOptionsTest, DefaultsAreValid) { EXPECT_TRUE(RootOptions().Validate().ok()); }

TEST(RootOptionsTest, Validate) {
  RootOptions o;
  o.max_turn_deg = 200;
  EXPECT_NE(o.Validate().message().find("max_turn_deg"), std::string::npos);
  o = RootOptions();
  o.max_extension_m = 0;
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_FALSE(AttachRoots(RootOptions(), {}, Ellipsoid{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0, 0.1)}).ok());
}

// A piece lying on the head 8 mm above the top of the scalp, level (hair whose upper part is
// hidden): its root goes on along the piece's direction and bends down onto the scalp, meeting it
// along the normal, with no kink where it joins the piece.
TEST(AttachRootTest, ExtendsAlongTheStrandOntoTheScalp) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 40; ++k) p.emplace_back(0.002 * k, 0.118, 0.0);  // root at x = 0, running +x
  const std::vector<Eigen::Vector3d> before = p;
  double ext = 0;
  ASSERT_EQ(AttachRoot(RootOptions(), kScalp, &p, &ext), RootOutcome::kExtended);
  EXPECT_NEAR(Height(p.front()), 0, 1e-6);
  EXPECT_GT(ext, 0.008);
  EXPECT_LT(ext, 0.03);
  EXPECT_LT(p.front().x(), -0.005);  // it went on the way the piece ran (toward -x)
  // The observed points are kept as they were, after the extension.
  ASSERT_GT(p.size(), before.size());
  const size_t added = p.size() - before.size();
  for (size_t k = 0; k < before.size(); ++k) EXPECT_EQ(p[added + k], before[k]);
  EXPECT_NEAR(PolylineLength(std::vector<Eigen::Vector3d>(p.begin(), p.begin() + long(added) + 1)), ext, 2e-4);
  // Smooth: the last extension segment continues the piece's first; the first meets the scalp
  // along its inward normal; nothing dips inside.
  EXPECT_LT(AngleDeg(p[added] - p[added - 1], before[1] - before[0]), 8);
  const Eigen::Vector3d n = NearestOnEllipsoid(kScalp.centre_m, kScalp.semi_axes_m, p.front()).normal;
  EXPECT_LT(AngleDeg(p[0] - p[1], -n), 12);
  for (const auto& q : p) EXPECT_GE(Height(q), -1e-6);
  for (size_t k = 1; k < added; ++k) EXPECT_LT((p[k] - p[k - 1]).norm(), 0.0012);
}

// A radial piece (hair standing up from the scalp) is extended straight down its own line.
TEST(AttachRootTest, RadialRootGoesStraightDown) {
  const Eigen::Vector3d up = Eigen::Vector3d(0.3, 1, 0.2).normalized();
  const EllipsoidPoint s = NearestOnEllipsoid(kScalp.centre_m, kScalp.semi_axes_m, kScalp.centre_m + 0.2 * up);
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 30; ++k) p.push_back(s.point + s.normal * (0.006 + 0.002 * k));
  double ext = 0;
  ASSERT_EQ(AttachRoot(RootOptions(), kScalp, &p, &ext), RootOutcome::kExtended);
  EXPECT_LT((p.front() - s.point).norm(), 2e-4);
  EXPECT_NEAR(ext, 0.006, 2e-4);
}

TEST(AttachRootTest, TrimsARootInsideAndLeavesOneOnTheScalp) {
  const Eigen::Vector3d n(0, 1, 0);
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 30; ++k) p.push_back(kScalp.centre_m + n * (0.096 + 0.002 * k));  // 4 mm inside at first
  double ext = 1;
  ASSERT_EQ(AttachRoot(RootOptions(), kScalp, &p, &ext), RootOutcome::kTrimmed);
  EXPECT_EQ(ext, 0);
  EXPECT_NEAR(Height(p.front()), 0, 1e-6);
  for (const auto& q : p) EXPECT_GE(Height(q), -1e-6);
  std::vector<Eigen::Vector3d> on(p);
  ASSERT_EQ(AttachRoot(RootOptions(), kScalp, &on, &ext), RootOutcome::kOnScalp);
  EXPECT_EQ(on, p);
}

// Gates: a root end whose direction turns away from the head, one too far from it, and one deep
// inside it cannot reach the scalp sensibly; they are dropped, or kept as they were.
TEST(AttachRootsTest, DropsOrKeepsUnreachableStrands) {
  std::vector<Eigen::Vector3d> away, far, deep, good;
  for (int k = 0; k <= 30; ++k) {
    away.emplace_back(0.0, 0.115 - 0.0014 * k, 0.002 * k);  // falls toward the head from its root: the root end points out
    far.emplace_back(0.0, 0.45 + 0.002 * k, 0.0);           // 34 cm above the scalp
    deep.emplace_back(0.0, 0.05, 0.002 * k * 0.1);          // well inside
    good.emplace_back(0.002 * k, 0.118, 0.0);
  }
  const std::vector<Strand> in{ToStrand(away), ToStrand(far), ToStrand(deep), ToStrand(good)};
  auto r = AttachRoots(RootOptions(), in, kScalp);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.turned_away, 1u);
  EXPECT_EQ(r->summary.too_far, 1u);
  EXPECT_EQ(r->summary.inside, 1u);
  EXPECT_EQ(r->summary.extended, 1u);
  EXPECT_EQ(r->summary.dropped, 3u);
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->source[0], 3u);
  EXPECT_EQ(r->outcome[0], RootOutcome::kExtended);
  EXPECT_GT(r->extrapolated_root_m[0], 0);
  RootOptions keep;
  keep.drop_unreachable = false;
  auto k = AttachRoots(keep, in, kScalp);
  ASSERT_TRUE(k.ok());
  ASSERT_EQ(k->strands.size(), 4u);
  EXPECT_EQ(k->outcome[0], RootOutcome::kTurnedAway);
  EXPECT_EQ(k->strands[1].points, in[1].points);
  EXPECT_EQ(k->extrapolated_root_m[1], 0);
  EXPECT_FALSE(AttachRoots(RootOptions(), {ToStrand({{0, 0, 0}, {0, NAN, 0}})}, kScalp).ok());
}

}  // namespace
}  // namespace hair::strands
