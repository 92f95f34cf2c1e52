#include "server/hair/spline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hair::strands {
namespace {

constexpr double kPi = std::numbers::pi;

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / kPi; }

// A helix of radius a and pitch 2 pi b, n points per turn over `turns` turns.
std::vector<Eigen::Vector3d> Helix(double a, double b, int per_turn, double turns) {
  std::vector<Eigen::Vector3d> p;
  const int n = int(per_turn * turns);
  for (int i = 0; i <= n; ++i) {
    const double t = 2 * kPi * i / per_turn;
    p.emplace_back(a * std::cos(t), a * std::sin(t), b * t);
  }
  return p;
}

TEST(StrandSplineTest, PassesThroughItsPoints) {
  const auto pts = Helix(0.01, 0.003, 24, 2);
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), pts.size());
  for (size_t j = 0; j < pts.size(); ++j) EXPECT_LT((s->Evaluate(s->knots()[j]) - pts[j]).norm(), 1e-12) << j;
}

TEST(StrandSplineTest, KnotsAreCentripetal) {
  std::vector<Eigen::Vector3d> pts{{0, 0, 0}, {0.04, 0, 0}, {0.05, 0, 0}};
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->knots()[1] - s->knots()[0], std::sqrt(0.04), 1e-12);
  EXPECT_NEAR(s->knots()[2] - s->knots()[1], std::sqrt(0.01), 1e-12);
}

// A circle of radius 2 cm has curvature 50 /m; 24 points per turn put the cubic within 1 % of it
// (the interpolation error of a cubic goes as h^4; 1 % is three times what we see).
TEST(StrandSplineTest, CircleCurvatureAndPlaneMeasures) {
  const auto pts = Helix(0.02, 0.0, 24, 1.5);
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok());
  for (double f = 0.2; f <= 0.8; f += 0.05) {
    const double t = s->t_begin() + f * (s->t_end() - s->t_begin());
    EXPECT_NEAR(s->Curvature(t), 50.0, 0.5) << f;
    EXPECT_NEAR(s->PlaneCurvature(t), 50.0, 0.5) << f;  // the circle lies in the X-Y plane
    EXPECT_NEAR(s->Torsion(t), 0.0, 1e-6) << f;
    // The tangent of the circle at angle phi is (-sin phi, cos phi): slope -cot(phi).
    const Eigen::Vector3d p = s->Evaluate(t);
    const double phi = std::atan2(p.y(), p.x());
    const double expect_angle = std::atan2(std::cos(phi), -std::sin(phi)) * 180 / kPi;
    double diff = std::fmod(std::abs(s->SlopeAngleDeg(t) - expect_angle), 180.0);
    EXPECT_LT(std::min(diff, 180 - diff), 0.5) << f;
    if (std::abs(std::sin(phi)) > 0.3) {
      EXPECT_NEAR(s->Slope(t), -std::cos(phi) / std::sin(phi), 0.05 * (1 + std::abs(s->Slope(t))));
    }
  }
}

// Helix r(t) = (a cos t, a sin t, b t): curvature a / (a^2 + b^2), torsion b / (a^2 + b^2).
TEST(StrandSplineTest, HelixCurvatureAndTorsion) {
  const double a = 0.01, b = 0.004;
  const auto pts = Helix(a, b, 32, 3);
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok());
  const double kappa = a / (a * a + b * b), tau = b / (a * a + b * b);
  for (double f = 0.15; f <= 0.85; f += 0.05) {
    const double t = s->t_begin() + f * (s->t_end() - s->t_begin());
    EXPECT_NEAR(s->Curvature(t), kappa, 0.01 * kappa) << f;
    // Torsion reads the third derivative, which a cubic holds piecewise constant: within 5 %.
    EXPECT_NEAR(s->Torsion(t), tau, 0.05 * tau) << f;
  }
  // A left-handed helix has the opposite torsion.
  auto mirrored = pts;
  for (auto& p : mirrored) p.z() = -p.z();
  auto m = StrandSpline::Fit(mirrored);
  ASSERT_TRUE(m.ok());
  EXPECT_NEAR(m->Torsion(0.5 * (m->t_begin() + m->t_end())), -tau, 0.05 * tau);
}

TEST(StrandSplineTest, DescribeStrandReadsEnds) {
  const auto pts = Helix(0.02, 0.0, 36, 0.5);  // a half circle from (0.02, 0) to (-0.02, 0)
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok());
  const StrandShape shape = DescribeStrand(*s, 0.003);
  EXPECT_NEAR(shape.length_m, kPi * 0.02, 1e-4);
  EXPECT_NEAR(shape.straight_distance_m, 0.04, 1e-9);
  EXPECT_NEAR(shape.mean_curvature_per_m, 50, 1.5);
  // The root leaves downward (-y), the tip leaves downward too.
  EXPECT_LT(AngleBetween(shape.root.outward, Eigen::Vector3d(0, -1, 0)), 5.0);
  EXPECT_LT(AngleBetween(shape.tip.outward, Eigen::Vector3d(0, -1, 0)), 5.0);
  EXPECT_NEAR(shape.root.curvature_per_m, 50, 3);
  EXPECT_NEAR(shape.tip.curvature_per_m, 50, 3);
  EXPECT_GT(std::abs(shape.root.slope), 10);  // nearly vertical
}

TEST(StrandSplineTest, SampleByArcLengthIsEven) {
  const auto pts = Helix(0.02, 0.005, 12, 2);
  auto s = StrandSpline::Fit(pts);
  ASSERT_TRUE(s.ok());
  const auto q = s->SampleByArcLength(25);
  ASSERT_EQ(q.size(), 25u);
  // Equal arcs of a helix have equal chords (each about 1 % shorter than its arc here).
  const double step = s->Length() / 24;
  for (size_t i = 1; i < q.size(); ++i) EXPECT_NEAR((q[i] - q[i - 1]).norm(), (q[1] - q[0]).norm(), 0.002 * step);
  EXPECT_NEAR((q[1] - q[0]).norm(), step, 0.015 * step);
}

TEST(StrandSplineTest, GuardsCoincidentAndTooFewPoints) {
  std::vector<Eigen::Vector3d> same{{0.1, 0.2, 0.3}, {0.1, 0.2, 0.3}, {0.1, 0.2, 0.3}};
  EXPECT_FALSE(StrandSpline::Fit(same).ok());
  EXPECT_FALSE(StrandSpline::Fit(std::vector<Eigen::Vector3d>{}).ok());
  std::vector<Eigen::Vector3d> dup{{0, 0, 0}, {0, 0, 0}, {0.01, 0, 0}, {0.01, 0, 0}, {0.02, 0.001, 0}};
  auto s = StrandSpline::Fit(dup);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->size(), 3u);
  for (double t = s->t_begin(); t <= s->t_end(); t += 0.01) {
    EXPECT_TRUE(s->Evaluate(t).allFinite());
    EXPECT_TRUE(std::isfinite(s->Curvature(t)));
    EXPECT_TRUE(std::isfinite(s->Torsion(t)));
  }
  // A straight line: zero curvature and torsion, a vertical one has infinite slope (not NaN).
  std::vector<Eigen::Vector3d> line{{0, 0, 0}, {0, -0.01, 0}, {0, -0.02, 0}, {0, -0.03, 0}};
  auto l = StrandSpline::Fit(line);
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(l->Curvature(0.1), 0);
  EXPECT_EQ(l->Torsion(0.1), 0);
  EXPECT_TRUE(std::isinf(l->Slope(0.1)));
  EXPECT_DOUBLE_EQ(l->SlopeAngleDeg(0.1), 90);
  std::vector<Eigen::Vector3d> nan{{0, 0, 0}, {NAN, 0, 0}};
  EXPECT_FALSE(StrandSpline::Fit(nan).ok());
}

TEST(StrandSplineTest, TwoPointsAreALine) {
  auto s = StrandSpline::Fit(std::vector<Eigen::Vector3d>{{0, 0, 0}, {0.02, 0, 0}});
  ASSERT_TRUE(s.ok());
  EXPECT_LT((s->Evaluate(0.5 * s->t_end()) - Eigen::Vector3d(0.01, 0, 0)).norm(), 1e-12);
  // Beyond the end the spline continues straight: the thesis's f(n + 1).
  EXPECT_LT((s->Evaluate(s->t_end() + s->last_step()) - Eigen::Vector3d(0.04, 0, 0)).norm(), 1e-12);
}

}  // namespace
}  // namespace hair::strands
