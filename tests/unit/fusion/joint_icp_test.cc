#include "server/fusion/joint_icp.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "common/core/units.h"

namespace hair::fusion {
namespace {

// A lumpy closed body about the rig origin, as four stations on a ring 0.6 m out see it: each
// station's cloud in its own frame (it looks along +z at the body), with normals toward it.
struct Ring {
  std::vector<RigidTransform> rig_from_station;
  std::vector<PointCloud> clouds;
  std::vector<std::pair<size_t, size_t>> pairs{{0, 1}, {1, 2}, {2, 3}, {3, 0}};
};

Ring LumpyBodyRing() {
  Ring ring;
  std::vector<Eigen::Vector3d> body, radial;
  const int n = 40000;
  for (int k = 0; k < n; ++k) {  // a Fibonacci sphere, pushed out by lumps no turn maps onto themselves
    const double y = 1 - 2 * (k + 0.5) / n, rho = std::sqrt(1 - y * y), phi = k * M_PI * (3 - std::sqrt(5.0));
    const Eigen::Vector3d d(rho * std::cos(phi), y, rho * std::sin(phi));
    const double r = 0.08 * (1 + 0.12 * std::sin(5 * d.x() + 1) * std::cos(4 * d.y()) + 0.08 * std::sin(7 * d.z() + 2 * d.x()));
    body.push_back(Eigen::Vector3d(1.0, 1.25, 0.9).cwiseProduct(d) * r);
    radial.push_back(d);
  }
  for (int s = 0; s < 4; ++s) {
    const Eigen::Matrix3d r(Eigen::AngleAxisd(s * M_PI / 2, Eigen::Vector3d::UnitY()));
    const Eigen::Vector3d eye = r * Eigen::Vector3d(0, 0, -0.6);
    const RigidTransform rig_from_station(r, eye);
    PointCloud cloud;
    for (size_t k = 0; k < body.size(); ++k) {
      const Eigen::Vector3d to_eye = (eye - body[k]).normalized();
      if (radial[k].dot(to_eye) < 0.35) continue;  // seen from this station, not too edge-on
      cloud.points.push_back((rig_from_station.Inverse() * body[k]).cast<float>());
    }
    ring.rig_from_station.push_back(rig_from_station);
    ring.clouds.push_back(WithNormals(cloud, 12));
  }
  return ring;
}

RigidTransform Moved(const RigidTransform& t, double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& shift) {
  return RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(deg), axis.normalized()) * t.R()), t.translation + shift);
}

TEST(JointIcpOptions, DefaultsAreValidAndMistakesAreNamed) {
  EXPECT_TRUE(JointIcpOptions{}.Validate().ok());
  JointIcpOptions o;
  o.min_eigen_ratio = 1;
  EXPECT_NE(o.Validate().message().find("min_eigen_ratio"), std::string::npos) << o.Validate().message();
  o = JointIcpOptions{};
  o.converged_move_m = 0;
  EXPECT_NE(o.Validate().message().find("converged_move_m"), std::string::npos) << o.Validate().message();
  o = JointIcpOptions{};
  o.prior_translation_m = -1;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(AlignJointly, BringsThreeMovedStationsHomeAtOnce) {
  const Ring ring = LumpyBodyRing();
  std::vector<RigidTransform> start = ring.rig_from_station;
  start[1] = Moved(start[1], 1.0, {1, 2, 0}, {0.008, -0.005, 0.004});
  start[2] = Moved(start[2], 1.0, {0, 1, 1}, {-0.006, 0.007, 0.005});
  start[3] = Moved(start[3], 1.0, {2, 0, 1}, {0.004, 0.006, -0.008});
  auto r = AlignJointly(JointIcpOptions{}, ring.clouds, ring.pairs, start, start);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.BriefReport();
  EXPECT_LT(r->summary.final_cost, r->summary.initial_cost);
  EXPECT_EQ(r->rig_from_station[0].translation, ring.rig_from_station[0].translation) << "the fixed station moved";
  for (size_t i = 1; i < 4; ++i) {
    const PoseError before = ComparePoses(start[i], ring.rig_from_station[i]);
    const PoseError e = ComparePoses(r->rig_from_station[i], ring.rig_from_station[i]);
    EXPECT_GT(before.rotation_deg, 0.9) << i;
    // Noise-free clouds: home to a small part of the move, however loosely the priors hold.
    EXPECT_LT(e.rotation_deg, 0.05) << i;
    EXPECT_LT(e.translation_m, 0.0005) << i;
  }
  ASSERT_EQ(r->pairs.size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    const IcpResult& p = r->pairs[k];
    EXPECT_EQ(p.summary.termination, Termination::kConverged) << k;
    EXPECT_GT(p.summary.correspondences, 200) << k;
    // The pair's relative pose is the refined poses', and its information is a real one.
    const RigidTransform rel = r->rig_from_station[ring.pairs[k].first].Inverse() * r->rig_from_station[ring.pairs[k].second];
    EXPECT_LT(ComparePoses(rel, p.target_from_source).rotation_deg, 1e-9) << k;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(p.information);
    EXPECT_GT(es.eigenvalues()(0), 0) << k;
  }
}

TEST(AlignJointly, FromTheTrueRigStaysThere) {
  const Ring ring = LumpyBodyRing();
  auto r = AlignJointly(JointIcpOptions{}, ring.clouds, ring.pairs, ring.rig_from_station, ring.rig_from_station);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (size_t i = 1; i < 4; ++i) {
    const PoseError e = ComparePoses(r->rig_from_station[i], ring.rig_from_station[i]);
    EXPECT_LT(e.rotation_deg, 0.02) << i;
    EXPECT_LT(e.translation_m, 0.0002) << i;
  }
}

TEST(AlignJointly, APairWhoseCloudsDoNotMeetFailsAndTheOthersStillAlign) {
  Ring ring = LumpyBodyRing();
  ring.pairs.push_back({0, 2});  // opposite stations: front and back share no surface
  std::vector<RigidTransform> start = ring.rig_from_station;
  start[2] = Moved(start[2], 0.5, {0, 1, 0}, {0.004, 0, 0});
  auto r = AlignJointly(JointIcpOptions{}, ring.clouds, ring.pairs, start, start);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->pairs[4].summary.termination, Termination::kFailed);
  EXPECT_NE(r->pairs[4].summary.message.find("point pairs within"), std::string::npos) << r->pairs[4].summary.message;
  EXPECT_LT(ComparePoses(r->rig_from_station[2], ring.rig_from_station[2]).translation_m, 0.0005);
}

TEST(AlignJointly, NamesWhatIsWrongWithItsInputs) {
  const Ring ring = LumpyBodyRing();
  const JointIcpOptions o;
  std::vector<RigidTransform> three(ring.rig_from_station.begin(), ring.rig_from_station.begin() + 3);
  auto r = AlignJointly(o, ring.clouds, ring.pairs, three, ring.rig_from_station);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("4 clouds, 3 initial poses"), std::string::npos) << r.status().message();
  std::vector<PointCloud> bare = ring.clouds;
  bare[2].normals.clear();
  r = AlignJointly(o, bare, ring.pairs, ring.rig_from_station, ring.rig_from_station);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cloud 2 has 0 normals"), std::string::npos) << r.status().message();
  r = AlignJointly(o, ring.clouds, {{1, 1}}, ring.rig_from_station, ring.rig_from_station);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("joins clouds 1 and 1"), std::string::npos) << r.status().message();
  JointIcpOptions far = o;
  far.fixed_station = 4;
  r = AlignJointly(far, ring.clouds, ring.pairs, ring.rig_from_station, ring.rig_from_station);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("fixed station 4 of 4"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace hair::fusion
