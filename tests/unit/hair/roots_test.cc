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
  o = RootOptions();
  o.flow_follow = 0;
  EXPECT_NE(o.Validate().message().find("flow_follow"), std::string::npos);
  o = RootOptions();
  o.min_descent_deg = 91;
  EXPECT_NE(o.Validate().message().find("min_descent_deg"), std::string::npos);
  EXPECT_FALSE(AttachRoots(RootOptions(), {}, Ellipsoid{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0, 0.1)}).ok());
}

// A piece lying on the head 8 mm above the top of the scalp, level (hair whose upper part is
// hidden): its root goes on along the piece's direction and bends down onto the scalp, meeting it
// along the normal, with no kink where it joins the piece.
RootOptions Curve() {
  RootOptions o;
  o.path = RootPath::kCurve;
  return o;
}

TEST(AttachRootTest, ExtendsAlongTheStrandOntoTheScalp) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 40; ++k) p.emplace_back(0.002 * k, 0.118, 0.0);  // root at x = 0, running +x
  const std::vector<Eigen::Vector3d> before = p;
  double ext = 0;
  ASSERT_EQ(AttachRoot(Curve(), kScalp, &p, &ext), RootOutcome::kExtended);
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
  for (const RootPath path : {RootPath::kCurve, RootPath::kFlow}) {
    std::vector<Eigen::Vector3d> q = p;
    RootOptions o;
    o.path = path;
    double ext = 0;
    ASSERT_EQ(AttachRoot(o, kScalp, &q, &ext), RootOutcome::kExtended) << RootPathName(path);
    EXPECT_LT((q.front() - s.point).norm(), 2e-4) << RootPathName(path);
    EXPECT_NEAR(ext, 0.006, 2e-4) << RootPathName(path);
  }
}

// With no hair near, the flow path holds the root's direction and descends at min_descent_deg:
// a level piece 8 mm above the top of the scalp meets it at that low angle, as a real root
// leaves the scalp, after about the 8 mm over the sine of that angle.
TEST(AttachRootTest, WithNoHairNearTheFlowPathDescendsAtItsLeastAngle) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 40; ++k) p.emplace_back(0.002 * k, 0.118, 0.0);
  const std::vector<Eigen::Vector3d> before = p;
  const RootOptions o;
  double ext = 0;
  ASSERT_EQ(AttachRoot(o, kScalp, &p, &ext), RootOutcome::kExtended);
  EXPECT_NEAR(Height(p.front()), 0, 1e-6);
  EXPECT_GT(ext, 0.02);
  EXPECT_LT(ext, 0.008 / std::sin(o.min_descent_deg * M_PI / 180) * 1.1);
  EXPECT_LT(p.front().x(), -0.015);
  const size_t added = p.size() - before.size();
  for (size_t k = 0; k < before.size(); ++k) EXPECT_EQ(p[added + k], before[k]);
  // It arrives at the least descent (give or take the last step's turn), nowhere inside, in steps.
  const Eigen::Vector3d n = NearestOnEllipsoid(kScalp.centre_m, kScalp.semi_axes_m, p.front()).normal;
  EXPECT_NEAR(90 - AngleDeg(p[1] - p[0], n), o.min_descent_deg, 4);
  for (const auto& q : p) EXPECT_GE(Height(q), -1e-6);
  for (size_t k = 1; k < added; ++k) EXPECT_LT((p[k] - p[k - 1]).norm(), 0.0012);
  EXPECT_LT(AngleDeg(p[added] - p[added - 1], before[1] - before[0]), 8);
}

// Hidden hair runs with the hair over it: a root end pointing along -x under a layer of hair that
// runs along z (traced either way) turns to run along z, and reaches the scalp.
TEST(AttachRootTest, TheFlowPathTurnsWithTheHairAroundIt) {
  std::vector<Strand> layer;
  for (int i = -6; i <= 6; ++i) {
    std::vector<Eigen::Vector3d> s;
    for (int k = -30; k <= 30; ++k) {
      const double z = 0.002 * k * (i % 2 == 0 ? 1 : -1), x = 0.004 * i;
      const EllipsoidPoint b = NearestOnEllipsoid(kScalp.centre_m, kScalp.semi_axes_m, kScalp.centre_m + Eigen::Vector3d(x, 0.1, z));
      s.push_back(b.point + 0.006 * b.normal);
    }
    layer.push_back(ToStrand(s));
  }
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 20; ++k) p.emplace_back(0.002 * k, 0.1136, 0.0);  // running +x, its root end points -x
  const HairFlow flow(layer, 0.002);
  double ext = 0;
  ASSERT_EQ(AttachRoot(RootOptions(), kScalp, &p, &ext, &flow), RootOutcome::kExtended);
  EXPECT_NEAR(Height(p.front()), 0, 1e-6);
  // Over its last 5 mm the extension runs along z, not x.
  const Eigen::Vector3d d = p[0] - p[5];
  EXPECT_GT(std::abs(d.z()), 3 * std::abs(d.x())) << d.transpose();
  for (const auto& q : p) EXPECT_GE(Height(q), -1e-6);
}

TEST(HairFlowTest, UnsignedMeanOfTheOtherStrandsNear) {
  const std::vector<Strand> s{ToStrand({{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}}), ToStrand({{0.02, 0.001, 0}, {0.0, 0.001, 0}}),
                              ToStrand({{0.01, 0.002, -0.01}, {0.01, 0.002, 0.01}})};
  const HairFlow flow(s, 0.001);
  Eigen::Vector3d d;
  // Strands 0 and 1 run along x, each its own way; near them the mean is x, signed by `along`.
  ASSERT_TRUE(flow.Direction({0.01, 0.0005, 0}, {-1, 0.2, 0}, 2, 0.004, 100, &d));
  EXPECT_LT(AngleDeg(d, {-1, 0, 0}), 1e-3);
  // Near strand 2 alone (along z), its direction; with strand 2 left out, none.
  ASSERT_TRUE(flow.Direction({0.01, 0.0019, 0.003}, {0, 0, -1}, size_t(-1), 0.003, 100, &d));
  EXPECT_LT(AngleDeg(d, {0, 0, -1}), 1e-3);
  EXPECT_FALSE(flow.Direction({0.01, 0.0019, 0.003}, {0, 0, -1}, 2, 0.003, 100, &d));
  EXPECT_FALSE(flow.Direction({0.5, 0.5, 0.5}, {1, 0, 0}, size_t(-1), 0.004, 100, &d));
}

TEST(AttachRootTest, TrimsARootInsideAndLeavesOneOnTheScalp) {
  const Eigen::Vector3d n(0, 1, 0);
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 30; ++k) p.push_back(kScalp.centre_m + n * (0.096 + 0.002 * k));  // 4 mm inside at first
  double ext = 1;
  ASSERT_EQ(AttachRoot(Curve(), kScalp, &p, &ext), RootOutcome::kTrimmed);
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

// Each strand is attached on its own, against the flow of the input strands: the same result on
// one thread as on four.
TEST(AttachRootsTest, TheResultIsTheSameOnAnyNumberOfThreads) {
  std::vector<Strand> in;
  for (int i = 0; i < 40; ++i) {
    std::vector<Eigen::Vector3d> s;
    const double a = 0.15 * i;
    for (int k = 0; k <= 30; ++k) s.emplace_back(0.06 * std::cos(a) + 0.002 * k, 0.12 - 0.0004 * k, 0.06 * std::sin(a));
    in.push_back(ToStrand(s));
  }
  RootOptions one, four;
  four.threads = 4;
  auto a = AttachRoots(one, in, kScalp), b = AttachRoots(four, in, kScalp);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_GT(a->summary.extended, 20u);
  ASSERT_EQ(a->strands.size(), b->strands.size());
  for (size_t i = 0; i < a->strands.size(); ++i) {
    EXPECT_EQ(a->strands[i].points, b->strands[i].points);
    EXPECT_EQ(a->outcome[i], b->outcome[i]);
    EXPECT_EQ(a->extrapolated_root_m[i], b->extrapolated_root_m[i]);
  }
  one.threads = 0;
  EXPECT_NE(one.Validate().message().find("threads"), std::string::npos);
}

}  // namespace
}  // namespace hair::strands
