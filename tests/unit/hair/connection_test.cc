#include "server/hair/connection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "server/hair/spline.h"

namespace hair::strands {
namespace {

// A hanging wavy strand: y from 0.08 down to -0.12 m, x = 8 mm sin(2 pi y / 60 mm), z = 5 mm y.
Eigen::Vector3d Wavy(double y) { return {0.008 * std::sin(2 * std::numbers::pi * y / 0.06), y, 0.05 * y}; }

// Points of Wavy at 2.5 mm steps of y over [y_top, y_bottom], root (top) first, moved by `shift`.
std::vector<Eigen::Vector3d> WavyPart(double y_top, double y_bottom, Eigen::Vector3d shift = Eigen::Vector3d::Zero()) {
  std::vector<Eigen::Vector3d> p;
  for (double y = y_top; y >= y_bottom - 1e-9; y -= 0.0025) p.push_back(Wavy(y) + shift);
  return p;
}

double DistanceToWavy(const Eigen::Vector3d& q) {
  double best = 1e9;
  for (double y = 0.1; y >= -0.15; y -= 1e-5) best = std::min(best, (Wavy(y) - q).norm());
  return best;
}

// The gates these tests were written against (the defaults before the traced strands' wrong joins
// made them stricter): a 35 mm gap, 50 deg; the tests' pieces are 15 mm apart.
ConnectionOptions WideGates() {
  ConnectionOptions o;
  o.max_gap_m = 0.035;
  o.max_angle_deg = 50;
  return o;
}

TEST(ConnectionOptionsTest, DefaultsAreValid) { EXPECT_TRUE(ConnectionOptions().Validate().ok()); }

TEST(ConnectionOptionsTest, ValidateNamesTheField) {
  ConnectionOptions o;
  o.max_gap_m = 0;
  EXPECT_NE(o.Validate().message().find("max_gap_m"), std::string::npos);
  o = ConnectionOptions();
  o.alpha_rad = o.beta_m = o.gamma_per_m = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = ConnectionOptions();
  o.slope_floor_rad = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = ConnectionOptions();
  o.max_angle_deg = 200;
  EXPECT_FALSE(o.Validate().ok());
  o = ConnectionOptions();
  o.classification = PieceClassification::kSkull;
  EXPECT_FALSE(ConnectPieces(o, {}, std::nullopt).ok());  // kSkull needs a skull
}

// A strand cut by a 15 mm gap comes back whole; the points put in the gap lie within 1.5 mm of
// the true curve (its wave bends 8 mm across 15 mm of gap; a straight chord would miss it by ~3
// mm) and the joined strand turns by less than 25 deg between neighbouring segments.
TEST(ConnectPiecesTest, TwoPiecesOfOneCurveConnectSmoothly) {
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.035, -0.12))};
  ConnectionOptions o = WideGates();
  o.classification = PieceClassification::kHeight;  // (4.5)
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.references, 1u);
  EXPECT_EQ(r->summary.pieces, 1u);
  ASSERT_EQ(r->connections.size(), 1u);
  EXPECT_EQ(r->connections[0].from, 0);
  EXPECT_EQ(r->connections[0].to, 1);
  EXPECT_NEAR(r->connections[0].gap_m, (Wavy(-0.02) - Wavy(-0.035)).norm(), 1e-9);
  EXPECT_TRUE(std::isfinite(r->connections[0].weight));
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->sources[0], (std::vector<int>{0, 1}));
  EXPECT_EQ(r->summary.strands_before, 2u);
  EXPECT_EQ(r->summary.strands_after, 1u);
  const auto joined = ToPoints(r->strands[0]);
  const size_t n0 = pieces[0].points.size(), n1 = pieces[1].points.size();
  ASSERT_GT(joined.size(), n0 + n1 + 3);  // D, C, E and the fill
  double worst = 0;
  for (size_t k = n0; k < joined.size() - n1; ++k) worst = std::max(worst, DistanceToWavy(joined[k]));
  EXPECT_LT(worst, 0.0015);
  for (size_t k = 1; k + 1 < joined.size(); ++k) {
    const Eigen::Vector3d a = joined[k] - joined[k - 1], b = joined[k + 1] - joined[k];
    EXPECT_LT(std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi, 25) << k;
  }
}

// The thesis's D, C, E alone (fill_step_m = 0): three points, in order, inside the gap.
TEST(ConnectPiecesTest, ThesisInterpolationPutsDCEInTheGap) {
  ConnectionOptions o = WideGates();
  o.fill_step_m = 0;
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.035, -0.12))};
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  const auto joined = ToPoints(r->strands[0]);
  const size_t n0 = pieces[0].points.size();
  ASSERT_EQ(joined.size(), n0 + pieces[1].points.size() + 3);
  auto spline_a = StrandSpline::Fit(pieces[0]);
  auto spline_b = StrandSpline::Fit(pieces[1]);
  const Eigen::Vector3d d = (spline_a->Evaluate(spline_a->t_end()) + spline_a->Evaluate(spline_a->t_end() + spline_a->last_step())) / 2;
  const Eigen::Vector3d e = (spline_b->Evaluate(spline_b->t_begin()) + spline_b->Evaluate(spline_b->t_begin() - spline_b->first_step())) / 2;
  EXPECT_LT((joined[n0] - d).norm(), 1e-6);
  EXPECT_LT((joined[n0 + 1] - (d + e) / 2).norm(), 1e-6);
  EXPECT_LT((joined[n0 + 2] - e).norm(), 1e-6);
  for (size_t k = n0 - 1; k < n0 + 3; ++k) EXPECT_GT(joined[k].y(), joined[k + 1].y());  // in order down the gap
}

TEST(ConnectPiecesTest, FarApartPiecesDoNotConnect) {
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.07, -0.12))};  // 50 mm apart
  ConnectionOptions o = WideGates();
  o.classification = PieceClassification::kHeight;
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->connections.empty());
  EXPECT_EQ(r->strands.size(), 2u);
  EXPECT_EQ(r->summary.rejected_by_distance, 1u);
  EXPECT_EQ(r->summary.pieces_unconnected, 1u);
}

TEST(ConnectPiecesTest, PieceAtNinetyDegreesDoesNotConnect) {
  std::vector<Eigen::Vector3d> sideways;
  const Eigen::Vector3d start = Wavy(-0.02) + Eigen::Vector3d(0, -0.01, 0);
  for (int k = 0; k < 30; ++k) sideways.push_back(start + Eigen::Vector3d(0.0025 * k, -0.0001 * k, 0));  // runs along +x
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(sideways)};
  auto r = ConnectPieces(WideGates(), pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->connections.empty());
  EXPECT_EQ(r->summary.rejected_by_angle, 1u);
}

// A piece beside the reference's tip, parallel to it but 8 mm to the side: the end directions
// agree, the gap's direction does not.
TEST(ConnectPiecesTest, ParallelNeighbourDoesNotConnect) {
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.0225, -0.12, Eigen::Vector3d(0, 0, 0.008)))};
  auto r = ConnectPieces(WideGates(), pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->connections.empty());
  EXPECT_EQ(r->summary.rejected_by_angle, 1u);
}

// Two strands 12 mm apart (across the plane of their wave), each cut by a 15 mm gap: both pieces
// can reach both tips, and each goes back to its own.
TEST(ConnectPiecesTest, TwoWaySelectionPairsEachPieceWithItsOwn) {
  const Eigen::Vector3d side(0, 0, 0.012);
  const std::vector<Strand> pieces{ToStrand(WavyPart(-0.04, -0.12)), ToStrand(WavyPart(0.08, -0.025)), ToStrand(WavyPart(0.08, -0.025, side)),
                                   ToStrand(WavyPart(-0.04, -0.12, side))};
  ConnectionOptions o = WideGates();
  o.max_offset_deg = 180;  // let only the weight decide
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->connections.size(), 2u);
  EXPECT_GE(r->summary.candidate_pairs, 4u);
  for (const Connection& c : r->connections) EXPECT_TRUE((c.from == 1 && c.to == 0) || (c.from == 2 && c.to == 3)) << c.from << "->" << c.to;
  EXPECT_EQ(r->strands.size(), 2u);
}

// A strand split twice is joined through both gaps: the middle piece, once joined, continues.
TEST(ConnectPiecesTest, StrandSplitTwiceComesBackWhole) {
  const std::vector<Strand> pieces{ToStrand(WavyPart(-0.07, -0.12)), ToStrand(WavyPart(0.08, 0.0)), ToStrand(WavyPart(-0.01, -0.06))};
  // By (4.5) the middle piece's root would pass for a reference's; the skull tells them apart.
  ConnectionOptions o = WideGates();
  o.classification = PieceClassification::kSkull;
  auto r = ConnectPieces(o, pieces, Sphere{Eigen::Vector3d(0, 0.05, 0), 0.03});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->sources[0], (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(r->summary.rounds, 2);
  // Without classes (the default) both gaps close in the first round.
  auto n = ConnectPieces(WideGates(), pieces, std::nullopt);
  ASSERT_TRUE(n.ok());
  ASSERT_EQ(n->strands.size(), 1u);
  EXPECT_EQ(n->sources[0], (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(n->summary.rounds, 1);
}

// Without classes two pieces whose tips each reach the other's root must not close into a loop.
TEST(ConnectPiecesTest, NoClassesNeverMakeALoop) {
  std::vector<Eigen::Vector3d> a, b;
  for (int k = 0; k <= 20; ++k) {
    const double phi = std::numbers::pi * (0.05 + 0.9 * k / 20);  // two halves of a 2 cm circle
    a.emplace_back(0.02 * std::cos(phi), 0.02 * std::sin(phi), 0);
    b.emplace_back(0.02 * std::cos(phi + std::numbers::pi), 0.02 * std::sin(phi + std::numbers::pi), 0);
  }
  ConnectionOptions o = WideGates();
  o.max_angle_deg = o.max_offset_deg = 90;
  auto r = ConnectPieces(o, {ToStrand(a), ToStrand(b)}, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->connections.size(), 1u);
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->sources[0].size(), 2u);
}

TEST(ConnectPiecesTest, SkullClassification) {
  const Sphere skull{Eigen::Vector3d(0, 0, 0), 0.07};
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.075, -0.02)), ToStrand(WavyPart(-0.035, -0.12))};
  ConnectionOptions o = WideGates();
  o.classification = PieceClassification::kSkull;
  auto r = ConnectPieces(o, pieces, skull);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->reference, (std::vector<bool>{true, false}));
  EXPECT_EQ(r->connections.size(), 1u);
}

// Division guards: a piece continuing exactly where the reference ends, in the same direction,
// with the same (zero) curvature, makes all three denominators of (4.12) zero; a zero-length piece
// and a single point cannot be measured. Nothing may come out NaN.
TEST(ConnectPiecesTest, DivisionGuards) {
  std::vector<Eigen::Vector3d> top, bottom;
  for (int k = 0; k <= 20; ++k) top.emplace_back(0, 0.08 - 0.0025 * k, 0);
  for (int k = 0; k <= 20; ++k) bottom.emplace_back(0, 0.03 - 0.0025 * k, 0);  // starts at the top's tip
  Strand zero = ToStrand({{0, -0.05, 0}, {0, -0.05, 0}, {0, -0.05, 0}});
  Strand single = ToStrand({{0.01, -0.05, 0}});
  const std::vector<Strand> pieces{ToStrand(top), ToStrand(bottom), zero, single, Strand{}};
  ConnectionOptions o = WideGates();
  o.height_delta_m = 0.01;  // (4.5): mean root height 0.055 m, so the bottom's root at 0.03 m is a piece
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.degenerate, 3u);
  ASSERT_EQ(r->connections.size(), 1u);
  EXPECT_TRUE(std::isfinite(r->connections[0].weight));
  EXPECT_EQ(r->strands.size(), 4u);
  for (const Strand& s : r->strands)
    for (const auto& p : s.points) EXPECT_TRUE(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
  // The joined strand has no doubled point where the ends touched.
  const auto joined = ToPoints(r->strands[0]);
  for (size_t k = 1; k < joined.size(); ++k) EXPECT_GT((joined[k] - joined[k - 1]).norm(), 1e-6) << k;
}

TEST(ConnectPiecesTest, PlaneWeightConnectsToo) {
  ConnectionOptions o = WideGates();
  o.plane_weight = true;
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.035, -0.12))};
  auto r = ConnectPieces(o, pieces, std::nullopt);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->connections.size(), 1u);
}

// The default gates join only short gaps: a 15 mm gap between two pieces of one wavy strand stays
// open (no connection is an outcome), while the wider gates join it.
TEST(ConnectPiecesTest, DefaultGatesLeaveAWideGapOpen) {
  const std::vector<Strand> pieces{ToStrand(WavyPart(0.08, -0.02)), ToStrand(WavyPart(-0.035, -0.12))};
  auto strict = ConnectPieces(ConnectionOptions(), pieces, std::nullopt);
  auto wide = ConnectPieces(WideGates(), pieces, std::nullopt);
  ASSERT_TRUE(strict.ok() && wide.ok());
  EXPECT_EQ(strict->connections.size(), 0u);
  EXPECT_EQ(strict->strands.size(), 2u);
  EXPECT_EQ(wide->connections.size(), 1u);
}

TEST(ConnectPiecesTest, RejectsNonFinitePoints) {
  const std::vector<Strand> pieces{ToStrand({{0, 0, 0}, {NAN, 0, 0}})};
  EXPECT_FALSE(ConnectPieces(ConnectionOptions(), pieces, std::nullopt).ok());
}

}  // namespace
}  // namespace hair::strands
