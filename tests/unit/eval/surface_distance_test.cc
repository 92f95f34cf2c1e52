#include "server/eval/surface_distance.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

TEST(SurfaceDistance, DefaultsAreValid) { EXPECT_TRUE(SurfaceDistanceOptions{}.Validate().ok()); }

TEST(SurfaceDistance, PointTriangleDistanceInEveryRegion) {
  Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_NEAR(PointTriangleDistance({0.2, 0.2, 0.5}, a, b, c), 0.5, 1e-12);         // face
  EXPECT_NEAR(PointTriangleDistance({-1, -1, 0}, a, b, c), std::sqrt(2.0), 1e-12);  // vertex a
  EXPECT_NEAR(PointTriangleDistance({0.5, -2, 0}, a, b, c), 2.0, 1e-12);            // edge ab
  EXPECT_NEAR(PointTriangleDistance({1, 1, 0}, a, b, c), std::sqrt(0.5), 1e-12);    // edge bc
}

TEST(SurfaceDistance, CloudAboveAPlaneAndBesideAStrand) {
  TrueSurface s;
  // A 1 m square in z = 0, as a grid of small triangles.
  const int n = 20;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) s.mesh.vertices.emplace_back(float(i) / n, float(j) / n, 0.f);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int a = j * (n + 1) + i;
      s.mesh.triangles.push_back({a, a + 1, a + n + 1});
      s.mesh.triangles.push_back({a + 1, a + n + 2, a + n + 1});
    }
  PointCloud c;
  for (int i = 0; i < 100; ++i) c.points.emplace_back(0.1f + 0.008f * i, 0.5f, (i % 2 ? 0.002f : -0.002f));
  auto r = DistanceToSurface({}, c, s);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->summary.mean_mm, 2.0, 1e-3);
  EXPECT_NEAR(r->summary.rms_mm, 2.0, 1e-3);
  EXPECT_NEAR(r->summary.p95_mm, 2.0, 1e-3);

  TrueSurface strand;
  Strand st;
  st.points = {{0, 0, 1}, {0, 0.1f, 1}};
  strand.strands = {st};
  strand.fibre_radius_m = 0;
  PointCloud q;
  q.points.emplace_back(0.003f, 0.05f, 1.0f);
  auto rs = DistanceToSurface({}, q, strand);
  ASSERT_TRUE(rs.ok());
  EXPECT_NEAR(rs->summary.max_mm, 3.0, 1e-4);
  EXPECT_FALSE(DistanceToSurface({}, {}, s).ok());
}

}  // namespace
}  // namespace hair::eval
