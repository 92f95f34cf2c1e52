#include "server/fusion/pose_graph.h"

#include <gtest/gtest.h>

namespace hair::fusion {
namespace {

RigidTransform Pose(double yaw_deg, const Eigen::Vector3d& t) {
  return RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY())), t);
}

RigidTransform Nudge(const RigidTransform& p, double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& dt) {
  return RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized())) * p.rotation, p.translation + dt);
}

// Four stations on a 1.2 m circle, 90 degrees apart, looking inwards.
std::vector<RigidTransform> Ring() {
  std::vector<RigidTransform> r;
  for (int k = 0; k < 4; ++k) {
    const double a = k * M_PI / 2;
    r.push_back(Pose(180 + k * 90.0, {1.2 * std::sin(a), 0, 1.2 * std::cos(a)}));
  }
  return r;
}

std::vector<PoseGraphEdge> RingEdges(const std::vector<RigidTransform>& truth, double information) {
  std::vector<PoseGraphEdge> e;
  for (int k = 0; k < 4; ++k) {
    const int a = k, b = (k + 1) % 4;
    e.push_back({a, b, truth[size_t(a)].Inverse() * truth[size_t(b)], Eigen::Matrix<double, 6, 6>::Identity() * information});
  }
  return e;
}

TEST(PoseGraphOptions, DefaultsAreValid) { EXPECT_TRUE(PoseGraphOptions{}.Validate().ok()); }

TEST(OptimizePoseGraph, ExactEdgesBringPerturbedPosesHome) {
  const auto truth = Ring();
  auto start = truth;
  start[1] = Nudge(start[1], 1.0, {1, 2, 0}, {0.01, 0, -0.005});
  start[2] = Nudge(start[2], -0.8, {0, 1, 1}, {-0.006, 0.008, 0.0});
  start[3] = Nudge(start[3], 0.5, {1, 0, 1}, {0.0, -0.01, 0.01});
  // ICP information for thousands of millimetre residuals is about 1e9; the prior is 2 deg / 2 cm.
  auto r = OptimizePoseGraph({}, start, RingEdges(truth, 1e9));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->summary.converged()) << r->summary.BriefReport();
  for (int k = 1; k < 4; ++k) {
    const PoseError e = ComparePoses(r->rig_from_node[size_t(k)], truth[size_t(k)]);
    EXPECT_LT(e.rotation_deg, 1e-3) << "node " << k;
    EXPECT_LT(e.translation_m, 1e-5) << "node " << k;
  }
  EXPECT_EQ(ComparePoses(r->rig_from_node[0], truth[0]).translation_m, 0.0);
}

TEST(OptimizePoseGraph, SpreadsALoopErrorOverTheEdges) {
  const auto truth = Ring();
  auto edges = RingEdges(truth, 1e9);
  // One edge carries a 4 mm error; chaining the others alone would leave it all on the closing station.
  edges[3].target_from_source = Nudge(edges[3].target_from_source, 0, Eigen::Vector3d::UnitX(), {0.004, 0, 0});
  auto r = OptimizePoseGraph({}, truth, edges);
  ASSERT_TRUE(r.ok());
  double worst = 0;
  for (int k = 1; k < 4; ++k) worst = std::max(worst, ComparePoses(r->rig_from_node[size_t(k)], truth[size_t(k)]).translation_m);
  // Chaining the exact edges from node 0 would put all 4 mm on one side of the loop; the graph
  // shares it, so every node moves, and none by the whole error.
  EXPECT_GT(worst, 0.0005);
  EXPECT_LT(worst, 0.004);
}

// An iterated refinement starts a pass where the last ended but keeps the priors on the given
// calibration: where the edges say nothing, the nodes go back to the prior, not stay at the start.
TEST(OptimizePoseGraph, PriorsHoldTheNodesToTheirOwnPosesNotToTheStart) {
  const auto truth = Ring();
  auto start = truth;
  for (int k = 1; k < 4; ++k) start[size_t(k)] = Nudge(start[size_t(k)], 0.8, {0, 1, 0}, {0.004, 0, 0.003});
  auto edges = RingEdges(truth, 1e-6);  // next to nothing: the priors (2 deg / 2 cm) decide
  auto r = OptimizePoseGraph({}, start, edges, truth);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto same = OptimizePoseGraph({}, start, edges);
  ASSERT_TRUE(same.ok()) << same.status().ToString();
  for (int k = 1; k < 4; ++k) {
    EXPECT_LT(ComparePoses(r->rig_from_node[size_t(k)], truth[size_t(k)]).rotation_deg, 0.01) << "node " << k;
    EXPECT_LT(ComparePoses(r->rig_from_node[size_t(k)], truth[size_t(k)]).translation_m, 1e-4) << "node " << k;
    // Without separate priors they sit at the start.
    EXPECT_LT(ComparePoses(same->rig_from_node[size_t(k)], start[size_t(k)]).translation_m, 1e-4) << "node " << k;
  }
  auto bad = OptimizePoseGraph({}, start, edges, std::vector<RigidTransform>(2));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("2 prior poses for 4 nodes"), std::string::npos) << bad.status().message();
}

TEST(OptimizePoseGraph, NamesANodeNoEdgeReaches) {
  const auto truth = Ring();
  auto edges = RingEdges(truth, 1e6);
  edges.erase(edges.begin() + 1, edges.begin() + 3);  // node 2 loses both its edges
  auto r = OptimizePoseGraph({}, truth, edges);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("node 2"), std::string::npos) << r.status().message();
  std::vector<PoseGraphEdge> bad{{0, 7, RigidTransform(), Eigen::Matrix<double, 6, 6>::Identity()}};
  EXPECT_FALSE(OptimizePoseGraph({}, truth, bad).ok());
}

}  // namespace
}  // namespace hair::fusion
