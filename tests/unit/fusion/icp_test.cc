#include "server/fusion/icp.h"

#include <gtest/gtest.h>

#include <random>

namespace hair::fusion {
namespace {

// A height field with bumps in both directions, so that no sliding leaves it unchanged: the
// kind of surface ICP must pin down in all six degrees of freedom.
PointCloud BumpySurface(double step_m, double noise_m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, noise_m);
  PointCloud c;
  for (double x = -0.15; x <= 0.15; x += step_m) {
    for (double y = -0.15; y <= 0.15; y += step_m) {
      const double z = 1.0 + 0.02 * std::sin(25 * x) * std::cos(18 * y) + 0.01 * std::sin(40 * y + 3 * x);
      const double dzdx = 0.02 * 25 * std::cos(25 * x) * std::cos(18 * y) + 0.01 * 3 * std::cos(40 * y + 3 * x);
      const double dzdy = -0.02 * 18 * std::sin(25 * x) * std::sin(18 * y) + 0.01 * 40 * std::cos(40 * y + 3 * x);
      c.points.emplace_back(float(x), float(y), float(z + (noise_m > 0 ? noise(rng) : 0)));
      c.normals.push_back(Eigen::Vector3f(float(dzdx), float(dzdy), -1.f).normalized());
    }
  }
  return c;
}

PointCloud Transformed(const PointCloud& c, const RigidTransform& t) {
  PointCloud out = c;
  for (auto& p : out.points) p = (t * p.cast<double>()).cast<float>();
  for (auto& n : out.normals) n = (t.R() * n.cast<double>()).cast<float>();
  return out;
}

RigidTransform Offset(double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  return RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized())), t);
}

TEST(IcpOptions, DefaultsAreValid) { EXPECT_TRUE(IcpOptions{}.Validate().ok()); }

TEST(IcpOptions, NamesWhatIsWrong) {
  IcpOptions o;
  o.initial_correspondence_m = 0.001;
  EXPECT_NE(o.Validate().message().find("initial_correspondence_m"), std::string::npos);
  o = {};
  o.max_iterations = 0;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(AlignPointToPlane, RecoversAKnownOffsetExactly) {
  const PointCloud target = BumpySurface(0.003, 0, 1);
  // The source is the target moved by the inverse of the truth, so target_from_source = truth.
  const RigidTransform truth = Offset(2.0, {0.3, 1, 0.2}, {0.012, -0.008, 0.01});
  const PointCloud source = Transformed(target, truth.Inverse());
  auto r = AlignPointToPlane({}, source, target, RigidTransform());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  const PoseError e = ComparePoses(r->target_from_source, truth);
  // Noise-free and the same samples: only the thinning's float rounding is left.
  EXPECT_LT(e.rotation_deg, 1e-3);
  EXPECT_LT(e.translation_m, 1e-5);
  EXPECT_LT(r->summary.rmse_m, 1e-5);
}

TEST(AlignPointToPlane, StaysWithinNoiseOnDifferentSamples) {
  // Two scans of the same surface, sampled on offset grids with 1 mm noise each (the temporal
  // filter's depth noise at 1.2 m); the truth is 1.5 deg and 2 cm off.
  const PointCloud target = BumpySurface(0.003, 0.001, 2);
  PointCloud scan = BumpySurface(0.0031, 0.001, 3);
  const RigidTransform truth = Offset(1.5, {1, 0.4, -0.3}, {-0.015, 0.01, 0.008});
  const PointCloud source = Transformed(scan, truth.Inverse());
  auto r = AlignPointToPlane({}, source, target, RigidTransform());
  ASSERT_TRUE(r.ok());
  EXPECT_NE(r->summary.termination, Termination::kFailed) << r->summary.BriefReport();
  // The surface sits 1 m from the origin the rotation turns about, so judge the pose where the
  // surface is: how far the estimate puts each source point from where the truth puts it.
  double worst_m = 0;
  for (const auto& p : source.points)
    worst_m = std::max(worst_m, (r->target_from_source * p.cast<double>() - truth * p.cast<double>()).norm());
  // 1 mm noise on each cloud, averaged over about 7,000 pairs: a tenth of a millimetre at the
  // centre, growing towards the corners with the small rotation error.
  EXPECT_LT(worst_m, 0.0003);
  EXPECT_LT(ComparePoses(r->target_from_source, truth).rotation_deg, 0.1);
  const OverlapScore s = EvaluateOverlap(source, target, r->target_from_source, 0.005);
  EXPECT_GT(s.fitness, 0.95);
  EXPECT_LT(s.rmse_m, 0.0025);
}

TEST(AlignPointToPlane, ClouldsThatDoNotMeetFail) {
  const PointCloud target = BumpySurface(0.005, 0, 1);
  const PointCloud source = Transformed(target, RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.0, 0, 0)));
  auto r = AlignPointToPlane({}, source, target, RigidTransform());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.termination, Termination::kFailed);
  EXPECT_NE(r->summary.message.find("point pairs within"), std::string::npos) << r->summary.message;
}

TEST(AlignPointToPlane, RejectsATargetWithoutNormals) {
  PointCloud target = BumpySurface(0.01, 0, 1);
  target.normals.clear();
  auto r = AlignPointToPlane({}, target, target, RigidTransform());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("normals"), std::string::npos);
  EXPECT_FALSE(AlignPointToPlane({}, PointCloud{}, BumpySurface(0.01, 0, 1), RigidTransform()).ok());
}

TEST(WithNormals, MatchTheSurfaceNormals) {
  const PointCloud c = BumpySurface(0.004, 0, 1);
  PointCloud bare = c;
  bare.normals.clear();
  const PointCloud n = WithNormals(bare, 10);
  ASSERT_EQ(n.normals.size(), c.size());
  double worst = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    const double cosang = std::min(1.0, double(n.normals[i].dot(c.normals[i])));
    worst = std::max(worst, std::acos(cosang) * 180 / M_PI);
  }
  // Turned towards the origin, as the analytic normals are (z < 0); 10 neighbours on 4 mm samples
  // of bumps 2 cm high bend the estimate by a few degrees at most.
  EXPECT_LT(worst, 10.0);
}

}  // namespace
}  // namespace hair::fusion
