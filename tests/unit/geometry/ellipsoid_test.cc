#include "common/geometry/ellipsoid.h"

#include <gtest/gtest.h>

#include <random>

namespace hair {
namespace {

// Against a brute-force search over the surface, inside and outside, and on the axes.
TEST(NearestOnEllipsoidTest, MatchesABruteForceSearch) {
  const Eigen::Vector3d c(0.01, -0.02, 0.5), a(0.08, 0.105, 0.1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  std::vector<Eigen::Vector3d> queries{c + Eigen::Vector3d(0.2, 0, 0), c, c + Eigen::Vector3d(0, 0.01, 0), c + Eigen::Vector3d(0, 0, -0.3)};
  for (int i = 0; i < 40; ++i) queries.push_back(c + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  for (const Eigen::Vector3d& q : queries) {
    const EllipsoidPoint e = NearestOnEllipsoid(c, a, q);
    EXPECT_NEAR(((e.point - c).array() / a.array()).square().sum(), 1.0, 1e-9);
    double best = 1e9;
    for (int i = 0; i <= 400; ++i)
      for (int j = 0; j <= 400; ++j) {
        const double th = M_PI * i / 400, ph = 2 * M_PI * j / 400;
        const Eigen::Vector3d s = c + Eigen::Vector3d(a.x() * std::sin(th) * std::cos(ph), a.y() * std::cos(th), a.z() * std::sin(th) * std::sin(ph));
        best = std::min(best, (s - q).norm());
      }
    EXPECT_LE(std::abs(e.signed_distance_m), best + 1e-9);
    EXPECT_GT(std::abs(e.signed_distance_m), best - 1e-3);  // the grid's spacing
    const bool inside = ((q - c).array() / a.array()).square().sum() < 1;
    EXPECT_EQ(e.signed_distance_m < 0, inside);
    EXPECT_NEAR(e.normal.norm(), 1, 1e-12);
    if (std::abs(e.signed_distance_m) > 1e-6) EXPECT_NEAR(std::abs((q - e.point).normalized().dot(e.normal)), 1, 1e-6);
  }
}

TEST(NearestOnEllipsoidTest, SphereIsRadial) {
  const EllipsoidPoint e = NearestOnEllipsoid(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.1), Eigen::Vector3d(0.3, 0.4, 0));
  EXPECT_NEAR(e.signed_distance_m, 0.4, 1e-12);
  EXPECT_LT((e.point - Eigen::Vector3d(0.06, 0.08, 0)).norm(), 1e-12);
  EXPECT_LT((e.normal - Eigen::Vector3d(0.6, 0.8, 0)).norm(), 1e-12);
}

}  // namespace
}  // namespace hair
