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

// A patch of an upright cylinder (axis along y through (0, 0, 1.1)), facing a camera at the
// origin: turning about its axis and sliding along it leave it unchanged, as a head on its neck
// nearly is.
PointCloud CylinderPatch(double step_m) {
  PointCloud c;
  for (double phi = -1.0; phi <= 1.0; phi += step_m / 0.1) {
    for (double y = -0.1; y <= 0.1; y += step_m) {
      c.points.emplace_back(float(0.1 * std::sin(phi)), float(y), float(1.1 - 0.1 * std::cos(phi)));
      c.normals.emplace_back(float(std::sin(phi)), 0.f, float(-std::cos(phi)));
    }
  }
  return c;
}

TEST(AlignPointToPlane, HoldsWhatASurfaceOfRevolutionLeavesOpenAndRecoversTheRest) {
  const PointCloud target = CylinderPatch(0.003);
  // The source is off by a turn about the axis and a slide along it, which the surface cannot
  // see, and by 4 mm and 3 mm across the axis, which it can.
  const Eigen::Vector3d axis_point(0, 0, 1.1);
  const RigidTransform turn = RigidTransform(Eigen::Matrix3d::Identity(), axis_point) * Offset(3.0, {0, 1, 0}, {0, 0.006, 0}) *
                              RigidTransform(Eigen::Matrix3d::Identity(), -axis_point);
  const RigidTransform truth = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.004, 0, -0.003)) * turn;
  const PointCloud source = Transformed(target, truth.Inverse());
  auto r = AlignPointToPlane({}, source, target, RigidTransform());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  EXPECT_EQ(r->summary.degenerate_directions, 2) << r->summary.BriefReport();
  // On the surface again (the same samples, so only float rounding is left)...
  EXPECT_LT(r->summary.rmse_m, 3e-5) << r->summary.BriefReport();
  // ...without following the turn or the slide: the pose stays near the start, 3 deg and 6 mm
  // from the truth. (What stays fixed is the step's component along the open twists about the
  // target origin, so the 4 mm across the axis costs a fifth of a degree of turn.)
  EXPECT_LT(ComparePoses(r->target_from_source, RigidTransform()).rotation_deg, 0.25);
  EXPECT_GT(ComparePoses(r->target_from_source, truth).rotation_deg, 2.75);
  EXPECT_LT(std::abs(r->target_from_source.translation.y()), 1e-4);
  // The edge's information says as much: next to nothing along the turn about the axis.
  const Eigen::Matrix<double, 6, 1> turn_twist = (Eigen::Matrix<double, 6, 1>() << 0, 1, 0, axis_point.cross(Eigen::Vector3d(0, 1, 0))).finished();
  const Eigen::Matrix<double, 6, 1> across = (Eigen::Matrix<double, 6, 1>() << 0, 0, 0, 0, 0, 1).finished();
  EXPECT_LT(turn_twist.dot(r->information * turn_twist), 1e-3 * across.dot(r->information * across));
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
  for (const auto& p : source.points) worst_m = std::max(worst_m, (r->target_from_source * p.cast<double>() - truth * p.cast<double>()).norm());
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
