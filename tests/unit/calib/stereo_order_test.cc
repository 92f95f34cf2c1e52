// Corner order and stereo (issue 16 item 1): a board projected through two known cameras, its
// corners in one view listed in each order a detector can return them; the canonical order
// (CanonicalCornerOrder) and the stereo result do not change, and a pair whose corners disagree
// is dropped and named.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "common/core/units.h"
#include "server/calib/board_views.h"
#include "server/calib/intrinsics.h"

namespace hair::calib {
namespace {

Intrinsics Camera() {
  Intrinsics k;
  k.width = 640, k.height = 480;
  k.fx = 530, k.fy = 532, k.cx = 322, k.cy = 241;
  return k;
}

// A board pose in a camera, and what that camera sees of it.
struct Projected {
  std::vector<Eigen::Vector2d> corners;  // ObjectPoints() order
  RigidTransform cam_from_board;
  Intrinsics k;
};

Projected Project(const BoardSpec& b, const Intrinsics& k, const RigidTransform& cam_from_board, double noise_px = 0, uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, noise_px);
  Projected p{{}, cam_from_board, k};
  for (const auto& o : b.ObjectPoints()) {
    const Eigen::Vector3d c = cam_from_board * o;
    p.corners.emplace_back(k.fx * c.x() / c.z() + k.cx + (noise_px > 0 ? n(rng) : 0), k.fy * c.y() / c.z() + k.cy + (noise_px > 0 ? n(rng) : 0));
  }
  return p;
}

// The image's brightness: the pixel's ray met with the board's plane, the square there dark
// when (floor(x / s) + floor(y / s)) is even (common/sim's board: dark at the first square).
double Grey(const BoardSpec& b, const Projected& p, const Eigen::Vector2d& px) {
  const Eigen::Vector3d ray((px.x() - p.k.cx) / p.k.fx, (px.y() - p.k.cy) / p.k.fy, 1);
  const RigidTransform board_from_cam = p.cam_from_board.Inverse();
  const Eigen::Vector3d o = board_from_cam.translation, d = board_from_cam.rotation * ray;
  const double t = -o.z() / d.z();
  const Eigen::Vector3d q = o + t * d;
  const double s = b.square_m;
  if (q.x() < -s || q.y() < -s || q.x() > b.cols * s || q.y() > b.rows * s) return 230;  // the white margin
  return ((int(std::floor(q.x() / s)) + int(std::floor(q.y() / s))) & 1) ? 220 : 30;
}

enum class Flip { kNone, kRows, kColumns, kBoth, kTransposed };
const char* FlipName(Flip f) {
  switch (f) {
    case Flip::kNone: return "as projected";
    case Flip::kRows: return "rows reversed";
    case Flip::kColumns: return "columns reversed";
    case Flip::kBoth: return "both reversed";
    case Flip::kTransposed: return "transposed";
  }
  return "";
}

// The corners as a detector may list them: still `cols` per row, from another corner of the grid.
// Transposed (rows of `rows`) applies to a square board only.
std::vector<Eigen::Vector2d> Flipped(const BoardSpec& b, const std::vector<Eigen::Vector2d>& c, Flip f) {
  std::vector<Eigen::Vector2d> out(c.size());
  for (int r = 0; r < b.rows; ++r)
    for (int k = 0; k < b.cols; ++k) {
      const int rr = (f == Flip::kRows || f == Flip::kBoth) ? b.rows - 1 - r : r;
      const int kk = (f == Flip::kColumns || f == Flip::kBoth) ? b.cols - 1 - k : k;
      out[size_t(r * b.cols + k)] = f == Flip::kTransposed ? c[size_t(k * b.cols + r)] : c[size_t(rr * b.cols + kk)];
    }
  return out;
}

// A board turned by yaw/pitch/roll in front of a camera at `distance`, centred on the optical axis plus `offset`.
RigidTransform Pose(const BoardSpec& b, double yaw_deg, double pitch_deg, double roll_deg, double distance_m,
                    const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(DegToRad(yaw_deg), Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(DegToRad(pitch_deg), Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(DegToRad(roll_deg), Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const Eigen::Vector3d centre(0.5 * (b.cols - 1) * b.square_m, 0.5 * (b.rows - 1) * b.square_m, 0);
  return RigidTransform(r, Eigen::Vector3d(0, 0, distance_m) + offset - r * centre);
}

double MaxDistance(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

// 9x6: one side odd, one even. Every listing comes back as the board's own order, even with the
// board upside down in the image (the colours decide, not the image's top-left).
TEST(CanonicalCornerOrder, AnOddByEvenBoardComesBackInItsOwnOrderFromEveryListing) {
  BoardSpec b;
  b.cols = 9, b.rows = 6, b.square_m = 0.025;
  for (double roll : {0.0, 35.0, 90.0, 180.0, -120.0}) {
    const Projected p = Project(b, Camera(), Pose(b, 20, -15, roll, 0.6));
    for (Flip f : {Flip::kNone, Flip::kRows, Flip::kColumns, Flip::kBoth}) {
      SCOPED_TRACE(std::string(FlipName(f)) + ", board rolled " + std::to_string(roll) + " deg");
      std::vector<Eigen::Vector2d> c = Flipped(b, p.corners, f);
      const CornerOrderBasis basis = CanonicalCornerOrder(
          b, [&](const Eigen::Vector2d& q) { return Grey(b, p, q); }, &c);
      EXPECT_EQ(basis, CornerOrderBasis::kBoardColours);
      EXPECT_LT(MaxDistance(c, p.corners), 1e-9);
    }
  }
}

// Without contrast an odd/even board falls back to the image convention.
TEST(CanonicalCornerOrder, WithoutContrastTheImageDecides) {
  BoardSpec b;
  b.cols = 9, b.rows = 6, b.square_m = 0.025;
  const Projected p = Project(b, Camera(), Pose(b, 10, 10, 180, 0.6));
  std::vector<Eigen::Vector2d> c = p.corners;
  EXPECT_EQ(CanonicalCornerOrder(
                b, [](const Eigen::Vector2d&) { return 128.0; }, &c),
            CornerOrderBasis::kImageConvention);
  EXPECT_LT(c.front().x() + c.front().y(), c.back().x() + c.back().y());
}

// 8x6 (both even) and 7x5 (both odd): the pattern is the same turned by 180 degrees, so every
// listing comes back in one order fixed by the image: right-handed, the first corner nearer the
// image's top-left. Upside down in the image, that is the board's order reversed: the ambiguity
// CanonicalCornerOrder documents.
TEST(CanonicalCornerOrder, AnEvenByEvenOrOddByOddBoardIsOrderedByTheImage) {
  for (auto [cols, rows] : {std::pair{8, 6}, std::pair{7, 5}}) {
    BoardSpec b;
    b.cols = cols, b.rows = rows, b.square_m = 0.025;
    for (double roll : {0.0, 30.0, 180.0}) {
      const Projected p = Project(b, Camera(), Pose(b, -20, 10, roll, 0.6));
      std::vector<Eigen::Vector2d> reversed = p.corners;
      std::reverse(reversed.begin(), reversed.end());
      const std::vector<Eigen::Vector2d>& expected = roll == 180.0 ? reversed : p.corners;
      for (Flip f : {Flip::kNone, Flip::kRows, Flip::kColumns, Flip::kBoth}) {
        SCOPED_TRACE(std::to_string(cols) + "x" + std::to_string(rows) + " " + FlipName(f) + ", rolled " + std::to_string(roll));
        std::vector<Eigen::Vector2d> c = Flipped(b, p.corners, f);
        EXPECT_EQ(CanonicalCornerOrder(
                      b, [&](const Eigen::Vector2d& q) { return Grey(b, p, q); }, &c),
                  CornerOrderBasis::kImageConvention);
        EXPECT_LT(MaxDistance(c, expected), 1e-9);
      }
    }
  }
}

// A square board, where a transposed listing is possible too (BoardSpec::Validate refuses such
// boards for calibration): the handedness step undoes the transposition's mirror, and the result is
// one of the board's turns by 90 degrees, right-handed, the first corner nearest the top-left.
TEST(CanonicalCornerOrder, ASquareBoardsTransposedListingComesBackRightHanded) {
  BoardSpec b;
  b.cols = 7, b.rows = 7, b.square_m = 0.025;
  const Projected p = Project(b, Camera(), Pose(b, 15, 10, 5, 0.6));
  std::vector<Eigen::Vector2d> c = Flipped(b, p.corners, Flip::kTransposed);
  CanonicalCornerOrder(
      b, [&](const Eigen::Vector2d& q) { return Grey(b, p, q); }, &c);
  EXPECT_LT(MaxDistance(c, p.corners), 1e-9);
}

TEST(CanonicalCornerOrder, AListOfTheWrongLengthIsLeftAsItIs) {
  BoardSpec b;
  std::vector<Eigen::Vector2d> c = {{5, 5}, {1, 1}};
  CanonicalCornerOrder(
      b, [](const Eigen::Vector2d&) { return 0.0; }, &c);
  EXPECT_EQ(c[0], Eigen::Vector2d(5, 5));
}

// Two cameras 12 cm apart, turned 4 degrees towards each other, and eight board poses both see.
class SimulatedPair : public ::testing::Test {
 protected:
  void SetUp() override {
    board_.cols = 9, board_.rows = 6, board_.square_m = 0.025;
    right_from_left_ = RigidTransform(Eigen::AngleAxisd(DegToRad(-4), Eigen::Vector3d::UnitY()).toRotationMatrix() *
                                          Eigen::AngleAxisd(DegToRad(1), Eigen::Vector3d::UnitX()).toRotationMatrix(),
                                      Eigen::Vector3d(-0.12, 0.003, 0.004));
    const double poses[][4] = {{0, 0, 0, 0.55},    {25, 0, 10, 0.6}, {-25, 5, -10, 0.65}, {0, 25, 170, 0.6},
                               {10, -25, 90, 0.7}, {18, 18, 0, 0.5}, {-18, -15, 45, 0.6}, {5, 10, -100, 0.75}};
    int k = 0;
    for (const auto& q : poses) {
      const RigidTransform left_from_board = Pose(board_, q[0], q[1], q[2], q[3], Eigen::Vector3d(0.06, 0.01 * (k % 3 - 1), 0));
      left_.push_back(Project(board_, Camera(), left_from_board, 0.1, uint64_t(2 * k + 1)));
      right_.push_back(Project(board_, Camera(), right_from_left_ * left_from_board, 0.1, uint64_t(2 * k + 2)));
      ++k;
    }
  }
  // The views as detected, optionally with one view's corners flipped, and put into the canonical order or not.
  std::vector<BoardView> Views(const std::vector<Projected>& p, std::map<size_t, Flip> flips, bool canonical) const {
    std::vector<BoardView> v;
    for (size_t i = 0; i < p.size(); ++i) {
      BoardView b;
      b.name = "pair " + std::to_string(i + 1);
      b.width = 640, b.height = 480, b.found = true;
      b.corners = Flipped(board_, p[i].corners, flips.count(i) ? flips.at(i) : Flip::kNone);
      if (canonical)
        CanonicalCornerOrder(
            board_, [&](const Eigen::Vector2d& q) { return Grey(board_, p[i], q); }, &b.corners);
      v.push_back(b);
    }
    return v;
  }
  BoardSpec board_;
  RigidTransform right_from_left_;
  std::vector<Projected> left_, right_;
};

void ExpectNear(const RigidTransform& a, const RigidTransform& b, double deg, double m) {
  EXPECT_LT((a.Inverse() * b).RotationAngleDeg(), deg);
  EXPECT_LT((a.translation - b.translation).norm(), m);
}

TEST_F(SimulatedPair, OneViewInEveryFlippedOrderLeavesTheStereoResultUnchanged) {
  auto base = CalibrateStereo({}, Views(left_, {}, true), Views(right_, {}, true), Camera(), Camera(), board_);
  ASSERT_TRUE(base.ok() && base->summary.converged()) << (base.ok() ? base->summary.message : base.status().ToString());
  EXPECT_EQ(base->summary.pairs, 8);
  ExpectNear(base->right_from_left, right_from_left_, 0.05, 0.0005);
  for (Flip f : {Flip::kRows, Flip::kColumns, Flip::kBoth}) {
    SCOPED_TRACE(FlipName(f));
    // Every right view listed in that order, and (separately) the left view of pair 3.
    std::map<size_t, Flip> all;
    for (size_t i = 0; i < right_.size(); ++i) all[i] = f;
    for (auto [l, r] : {std::pair{std::map<size_t, Flip>{}, all}, std::pair{std::map<size_t, Flip>{{2, f}}, std::map<size_t, Flip>{}}}) {
      auto s = CalibrateStereo({}, Views(left_, l, true), Views(right_, r, true), Camera(), Camera(), board_);
      ASSERT_TRUE(s.ok() && s->summary.converged()) << (s.ok() ? s->summary.message : s.status().ToString());
      EXPECT_EQ(s->summary.pairs, 8);
      EXPECT_TRUE(s->dropped.empty());
      EXPECT_NEAR(s->summary.baseline_m, base->summary.baseline_m, 1e-9);
      ExpectNear(s->right_from_left, base->right_from_left, 1e-6, 1e-9);
      EXPECT_NEAR(s->summary.rms_px, base->summary.rms_px, 1e-9);
    }
  }
}

// Without the canonical order (corners as a detector listed them), a pair flipped in one view is
// dropped and named, and the rest still give the extrinsic.
TEST_F(SimulatedPair, APairFlippedInOneViewIsDroppedAndNamed) {
  for (Flip f : {Flip::kRows, Flip::kColumns, Flip::kBoth}) {
    SCOPED_TRACE(FlipName(f));
    auto s = CalibrateStereo({}, Views(left_, {}, false), Views(right_, {{4, f}}, false), Camera(), Camera(), board_);
    ASSERT_TRUE(s.ok() && s->summary.converged()) << (s.ok() ? s->summary.message : s.status().ToString());
    EXPECT_EQ(s->summary.pairs, 7);
    ASSERT_EQ(s->dropped.size(), 1u);
    EXPECT_EQ(s->dropped[0].name, "pair 5");
    EXPECT_NE(s->dropped[0].dropped_because.find("disagree"), std::string::npos) << s->dropped[0].dropped_because;
    EXPECT_FALSE(s->views[4].used);
    ExpectNear(s->right_from_left, right_from_left_, 0.05, 0.0005);
  }
}

// A pair whose right view shows another board placement: each view fits its camera, the pair does
// not fit the others. Named, with the reason.
TEST_F(SimulatedPair, APairThatCannotBeReconciledIsNamed) {
  std::vector<BoardView> r = Views(right_, {}, true);
  r[6].corners = r[1].corners;  // pair 7's right image is pair 2's
  auto s = CalibrateStereo({}, Views(left_, {}, true), r, Camera(), Camera(), board_);
  ASSERT_TRUE(s.ok() && s->summary.converged()) << (s.ok() ? s->summary.message : s.status().ToString());
  ASSERT_EQ(s->dropped.size(), 1u);
  EXPECT_EQ(s->dropped[0].name, "pair 7");
  EXPECT_EQ(s->summary.dropped_pairs, 1);
  ExpectNear(s->right_from_left, right_from_left_, 0.05, 0.0005);
}

// Corners that disagree in every pair (the right views all listed from the far end, the old
// failure): no consensus to drop by, so the joint solve's RMS is far above the views' own, and the
// message says the correspondences disagree and names pairs, rather than "did not converge".
TEST_F(SimulatedPair, EveryPairDisagreeingSaysSoAndNamesThePairs) {
  std::map<size_t, Flip> all;
  for (size_t i = 0; i < right_.size(); ++i) all[i] = i % 2 ? Flip::kBoth : Flip::kColumns;
  auto s = CalibrateStereo({}, Views(left_, {}, false), Views(right_, all, false), Camera(), Camera(), board_);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->summary.termination, Termination::kNoConvergence);
  EXPECT_NE(s->summary.message.find("corners disagree"), std::string::npos) << s->summary.message;
  EXPECT_NE(s->summary.message.find("pair "), std::string::npos) << s->summary.message;
  EXPECT_EQ(s->summary.message.find("did not converge"), std::string::npos) << s->summary.message;
  EXPECT_GT(s->summary.rms_px, 3 * s->summary.own_rms_px);
}

TEST(StereoOptions, DefaultsAreValidAndNonsenseIsRefused) {
  EXPECT_TRUE(StereoOptions{}.Validate().ok());
  StereoOptions o;
  o.pair_rms_factor = 1;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_pair_rotation_deg = 0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace hair::calib
