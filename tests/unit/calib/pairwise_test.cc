#include "server/calib/pairwise.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "server/calib/board_views.h"

namespace hair::calib {
namespace {

// A 9x6 board 1.1 m in front of station A, seen by station B, which stands 90 degrees round the
// rig as the neighbours do.
struct Scene {
  RigidTransform a_from_board, b_from_a;
  CornerPairs pairs;
};

Scene MakeScene(double depth_noise_m, int outliers, uint64_t seed) {
  Scene s;
  // Station A at the origin looking along +z at the rig centre 1.2 m away; station B a quarter
  // turn round the centre, at (-1.2, 0, 1.2) looking along +x. OpenCV axes: y down.
  Eigen::Matrix3d a_from_b_rot;
  a_from_b_rot.col(0) = Eigen::Vector3d(0, 0, -1);
  a_from_b_rot.col(1) = Eigen::Vector3d(0, 1, 0);
  a_from_b_rot.col(2) = Eigen::Vector3d(1, 0, 0);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.03, Eigen::Vector3d(0.3, 0.2, 1).normalized()).toRotationMatrix();
  s.b_from_a = RigidTransform(a_from_b_rot * tilt, Eigen::Vector3d(-1.2, 0.02, 1.2)).Inverse();
  // The board between them, its printed side (-z of the board frame) towards both.
  Eigen::Matrix3d board_rot;
  const Eigen::Vector3d z = Eigen::Vector3d(1, 0.1, 1).normalized(), x = Eigen::Vector3d(1, 0, -1).normalized();
  board_rot.col(0) = x;
  board_rot.col(1) = z.cross(x).normalized();
  board_rot.col(2) = z;
  board_rot.col(0) = board_rot.col(1).cross(board_rot.col(2));
  s.a_from_board = RigidTransform(board_rot, Eigen::Vector3d(-0.45, -0.1, 0.75));
  BoardSpec board;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, depth_noise_m > 0 ? depth_noise_m : 1);
  // Depth noise along each camera's viewing ray, as a Kinect's.
  auto along_ray = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return depth_noise_m > 0 ? Eigen::Vector3d(p + noise(rng) * p.normalized()) : p;
  };
  for (const auto& o : board.ObjectPoints()) {
    Eigen::Vector3d pa = s.a_from_board * o;
    s.pairs.in_a.push_back(along_ray(pa));
    s.pairs.in_b.push_back(along_ray(s.b_from_a * pa));
  }
  for (int k = 0; k < outliers; ++k) s.pairs.in_b[size_t(7 + 11 * k)] += Eigen::Vector3d(0, 0, 0.06);  // flying pixels
  s.pairs.cols = board.cols;
  return s;
}

TEST(CorrespondenceOptions, DefaultsAreValid) { EXPECT_TRUE(CorrespondenceOptions{}.Validate().ok()); }

TEST(PairwiseExtrinsics, BothMethodsAreExactOnExactCorners) {
  Scene s = MakeScene(0, 0, 1);
  auto a = BoardPlaneExtrinsic(s.pairs);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  PoseError ea = ComparePoses(*a, s.b_from_a);
  EXPECT_LT(ea.rotation_deg, 1e-6);
  EXPECT_LT(ea.translation_m, 1e-9);
  auto b = CornerCorrespondenceExtrinsic({}, s.pairs);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  PoseError eb = ComparePoses(b->b_from_a, s.b_from_a);
  EXPECT_LT(eb.rotation_deg, 1e-6);
  EXPECT_LT(eb.translation_m, 1e-9);
  EXPECT_EQ(b->dropped, 0);
}

TEST(PairwiseExtrinsics, UnderKinectNoiseBothRecoverThePoseAndCorrespondencesRejectFlyingPixels) {
  // sigma 1.7 mm at 1.1 m (1.4e-3 z^2), plus three corners 6 cm off in B.
  double worst_a_deg = 0, worst_b_deg = 0, worst_a_mm = 0, worst_b_mm = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Scene s = MakeScene(1.7e-3, 3, seed);
    auto b = CornerCorrespondenceExtrinsic({}, s.pairs);
    ASSERT_TRUE(b.ok()) << b.status().ToString();
    EXPECT_GE(b->dropped, 3) << "seed " << seed;
    PoseError eb = ComparePoses(b->b_from_a, s.b_from_a);
    worst_b_deg = std::max(worst_b_deg, eb.rotation_deg);
    worst_b_mm = std::max(worst_b_mm, eb.translation_m * 1e3);
    Scene clean = MakeScene(1.7e-3, 0, seed);  // the plane method has no outlier rejection
    auto a = BoardPlaneExtrinsic(clean.pairs);
    ASSERT_TRUE(a.ok());
    PoseError ea = ComparePoses(*a, clean.b_from_a);
    worst_a_deg = std::max(worst_a_deg, ea.rotation_deg);
    worst_a_mm = std::max(worst_a_mm, ea.translation_m * 1e3);
  }
  std::printf("20 seeds, sigma 1.7 mm: plane method worst %.3f deg %.2f mm; correspondences (3 outliers each) worst %.3f deg %.2f mm\n", worst_a_deg,
              worst_a_mm, worst_b_deg, worst_b_mm);
  EXPECT_LT(worst_b_deg, 0.5);
  EXPECT_LT(worst_b_mm, 5.0);
  EXPECT_LT(worst_a_deg, 1.5);
  EXPECT_LT(worst_a_mm, 10.0);
}

TEST(PairwiseExtrinsics, MalformedInputIsRefused) {
  CornerPairs p;
  p.in_a.resize(54);
  p.in_b.resize(53);
  EXPECT_FALSE(BoardPlaneExtrinsic(p).ok());
  EXPECT_FALSE(CornerCorrespondenceExtrinsic({}, p).ok());
  CorrespondenceOptions bad;
  bad.outlier_factor = 0.5;
  Scene s = MakeScene(0, 0, 1);
  EXPECT_FALSE(CornerCorrespondenceExtrinsic(bad, s.pairs).ok());
}

}  // namespace
}  // namespace hair::calib
