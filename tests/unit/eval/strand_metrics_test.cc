#include "server/eval/strand_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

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

namespace brute {

// CompareStrands's definition computed the slow way: every pair of resampled points.
struct Oriented {
  std::vector<Eigen::Vector3f> p, t;
};
Oriented Orient(const std::vector<Strand>& strands) {
  Oriented o;
  for (const Strand& raw : strands) {
    const Strand s = ResampleStrand(raw, 0.001);
    const size_t n = s.points.size();
    if (n < 2) continue;
    for (size_t i = 0; i < n; ++i) {
      const auto& a = s.points[i == 0 ? 0 : i - 1];
      const auto& b = s.points[i + 1 == n ? n - 1 : i + 1];
      const Eigen::Vector3f t(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
      o.p.emplace_back(s.points[i][0], s.points[i][1], s.points[i][2]);
      o.t.push_back(t.norm() > 0 ? t.normalized() : Eigen::Vector3f::UnitX());
    }
  }
  return o;
}
double Matched(const Oriented& from, const Oriented& to, const StrandThreshold& th) {
  const float d2 = float(th.distance_m * th.distance_m), c = float(std::cos(th.angle_deg * M_PI / 180));
  size_t m = 0;
  for (size_t i = 0; i < from.p.size(); ++i)
    for (size_t j = 0; j < to.p.size(); ++j)
      if ((from.p[i] - to.p[j]).squaredNorm() < d2 && std::abs(from.t[i].dot(to.t[j])) >= c) {
        ++m;
        break;
      }
  return double(m) / double(from.p.size());
}

}  // namespace brute

// Dense, tangled strands (hundreds of points within 4 mm, every direction): the nearest-first
// search gives exactly the scores of checking every pair.
TEST(StrandMetrics, DenseTangleMatchesTheExhaustiveDefinition) {
  uint32_t state = 12345;
  auto uniform = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1 << 24);
  };
  auto tangle = [&](int n) {
    std::vector<Strand> out;
    for (int s = 0; s < n; ++s) {
      Strand st;
      Eigen::Vector3f p(0.01f * uniform(), 0.01f * uniform(), 0.01f * uniform());
      const Eigen::Vector3f d = Eigen::Vector3f(uniform() - 0.5f, uniform() - 0.5f, uniform() - 0.5f).normalized();
      for (int k = 0; k < 12; ++k, p += 0.001f * d) st.points.push_back({p.x(), p.y(), p.z()});
      out.push_back(st);
    }
    return out;
  };
  const auto est = tangle(300), truth = tangle(300);
  auto r = CompareStrands({}, est, truth);
  ASSERT_TRUE(r.ok());
  const brute::Oriented e = brute::Orient(est), t = brute::Orient(truth);
  ASSERT_EQ(r->estimate_points, e.p.size());
  for (const auto& s : r->scores) {
    EXPECT_DOUBLE_EQ(s.precision, brute::Matched(e, t, s.threshold)) << s.threshold.distance_m;
    EXPECT_DOUBLE_EQ(s.recall, brute::Matched(t, e, s.threshold)) << s.threshold.distance_m;
    EXPECT_GT(s.precision, 0.05);  // neither trivially 0 nor 1
    EXPECT_LT(s.precision, 0.999);
  }
}

}  // namespace
}  // namespace hair::eval
