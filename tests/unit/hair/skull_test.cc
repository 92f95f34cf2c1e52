#include "server/hair/skull.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "server/eval/skull_error.h"

namespace hair::strands {
namespace {

// Points on an axis-aligned ellipsoid above the given elevation, Gaussian noise along the radius.
std::vector<Eigen::Vector3f> EllipsoidPoints(const Eigen::Vector3d& c, const Eigen::Vector3d& axes, double min_elevation_deg, double noise_m,
                                             size_t n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, noise_m);
  std::vector<Eigen::Vector3f> out;
  while (out.size() < n) {
    Eigen::Vector3d d(u(*rng), u(*rng), u(*rng));
    if (d.norm() > 1 || d.norm() < 0.1) continue;
    d.normalize();
    if (std::asin(d.y()) < min_elevation_deg * M_PI / 180) continue;
    const Eigen::Vector3d s = d.cwiseProduct(axes);
    out.push_back((c + s + s.normalized() * g(*rng)).cast<float>());
  }
  return out;
}

TEST(SkullTest, DefaultsAreValid) { EXPECT_TRUE(SkullOptions().Validate().ok()); }

TEST(SkullTest, ValidateNamesTheBadField) {
  SkullOptions o;
  o.envelope_percentile = 1.5;
  EXPECT_NE(o.Validate().message().find("envelope_percentile"), std::string::npos);
  o = SkullOptions();
  o.min_radius_m = 0.3;
  EXPECT_FALSE(o.Validate().ok());
  o = SkullOptions();
  o.rounds = 0;
  EXPECT_NE(o.Validate().message().find("rounds"), std::string::npos);
  EXPECT_FALSE(EstimateSkull(SkullOptions(), {}, {}).ok());
}

// A 9 cm sphere seen above 10 deg below its centre, 1 mm noise, and 15 % stray points: hair
// hanging below the head and fly-aways outside it. The robust fit finds the centre and radius
// within 2 mm (the envelope's 20th percentile sits 0.84 sigma inside the surface); the thesis's
// extent-based sphere is thrown by the hanging hair.
TEST(SkullTest, RobustFitOnANoisyPartialSphereWithOutliers) {
  std::mt19937 rng(7);
  const Eigen::Vector3d centre(0.01, 0.02, -0.005);
  const double radius = 0.09;
  auto hair = EllipsoidPoints(centre, Eigen::Vector3d::Constant(radius), -10, 0.001, 6000, &rng);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 700; ++i)  // hanging hair behind the head, down to the shoulders
    hair.push_back((centre + Eigen::Vector3d(0.08 * u(rng), -0.08 - 0.1 * (u(rng) + 1), -0.09 - 0.04 * (u(rng) + 1))).cast<float>());
  for (int i = 0; i < 350; ++i) {  // fly-aways 1 to 6 cm out
    Eigen::Vector3d d(u(rng), std::abs(u(rng)), u(rng));
    hair.push_back((centre + d.normalized() * (radius + 0.01 + 0.025 * (u(rng) + 1))).cast<float>());
  }
  Result<SkullResult> r = EstimateSkull(SkullOptions(), hair, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.message;
  const double robust_centre = (r->robust.centre_m - centre).norm(), thesis_centre = (r->thesis.centre_m - centre).norm();
  EXPECT_LT(robust_centre, 0.002);
  EXPECT_NEAR(r->robust.radius_m, radius, 0.002);
  EXPECT_GT(thesis_centre, 2 * robust_centre);
  EXPECT_GT(std::abs(r->thesis.radius_m - radius), 0.01);
  EXPECT_GT(r->summary.sphere_inliers, 50u);
  EXPECT_GT(r->summary.top_points, 0u);
}

// The bare forehead pins the skull's own radius; the hair elsewhere lies 12 mm out. The
// concentric fit recovers both the skull (within 2 mm) and the hair layer's thickness.
TEST(SkullTest, BareSurfaceAndHairLayerOffset) {
  std::mt19937 rng(11);
  const Eigen::Vector3d centre(0, 0.005, 0.01);
  const double radius = 0.09, layer = 0.012;
  std::vector<Eigen::Vector3f> hair, bare;
  for (const auto& p : EllipsoidPoints(centre, Eigen::Vector3d::Constant(radius), -10, 0.001, 8000, &rng)) {
    const Eigen::Vector3d d = (p.cast<double>() - centre).normalized();
    const double el = std::asin(d.y()) * 180 / M_PI;
    if (d.z() > 0.6 && el < 35)
      bare.push_back(p);  // forehead and brow, facing +Z
    else
      hair.push_back((p.cast<double>() + d * layer).cast<float>());
  }
  ASSERT_GT(bare.size(), 200u);
  Result<SkullResult> r = EstimateSkull(SkullOptions(), hair, bare);
  ASSERT_TRUE(r.ok());
  EXPECT_LT((r->robust.centre_m - centre).norm(), 0.002);
  EXPECT_NEAR(r->robust.radius_m, radius, 0.002);
  EXPECT_NEAR(r->summary.hair_offset_m, layer, 0.003);
  // Without the offset the sphere sits between skin and hair.
  SkullOptions no_offset;
  no_offset.fit_hair_offset = false;
  Result<SkullResult> r2 = EstimateSkull(no_offset, hair, bare);
  ASSERT_TRUE(r2.ok());
  EXPECT_GT(std::abs(r2->robust.radius_m - radius), std::abs(r->robust.radius_m - radius));
}

// The simulator's head is an ellipsoid of 8.4 x 10.5 x 10.3 cm semi-axes: the ellipsoid fit
// finds its centre within 3 mm and its axes within 4 mm from the cranium seen above its centre.
TEST(SkullTest, EllipsoidFitOnTheCranium) {
  std::mt19937 rng(3);
  const Eigen::Vector3d centre(0.002, -0.004, 0.003), axes(0.084, 0.105, 0.103);
  const auto hair = EllipsoidPoints(centre, axes, -5, 0.001, 8000, &rng);
  Result<SkullResult> r = EstimateSkull(SkullOptions(), hair, {});
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->ellipsoid.has_value()) << r->summary.message;
  EXPECT_LT((r->ellipsoid->centre_m - centre).norm(), 0.003);
  EXPECT_LT((r->ellipsoid->semi_axes_m - axes).cwiseAbs().maxCoeff(), 0.004);
}

TEST(SkullTest, TooFewPointsFailsKeepingTheThesisSphere) {
  std::mt19937 rng(5);
  const auto hair = EllipsoidPoints(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.09), 0, 0.001, 8, &rng);
  Result<SkullResult> r = EstimateSkull(SkullOptions(), hair, {});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.termination, Termination::kFailed);
  EXPECT_EQ(r->robust.centre_m, r->thesis.centre_m);
}

TEST(SkullErrorTest, CentreAndRadiusAgainstTheTruthHead) {
  eval::TruthHead truth;
  truth.centre_m = Eigen::Vector3d(0, 0, 0);
  truth.semi_axes_m = Eigen::Vector3d(0.084, 0.105, 0.102);
  const eval::SkullError e = eval::CompareSkullSphere(Eigen::Vector3d(0.003, -0.004, 0), 0.1, truth);
  EXPECT_NEAR(e.centre_error_m, 0.005, 1e-12);
  EXPECT_NEAR(e.radius_error_m, 0.1 - 0.097, 1e-12);
  const eval::SkullError f = eval::CompareSkullEllipsoid(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.091, 0.1, 0.1), truth);
  EXPECT_NEAR(f.axes_error_m.x(), 0.007, 1e-12);
  EXPECT_NEAR(f.radius_error_m, 0.0, 1e-12);
}

}  // namespace
}  // namespace hair::strands
