#include "server/hair/smoothing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "server/hair/spline.h"

namespace hair::strands {
namespace {

TEST(SmoothingOptionsTest, DefaultsAreValid) {
  const SmoothingOptions o;
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_EQ(o.samples, 30);
  EXPECT_EQ(o.median_window, 9);
  EXPECT_EQ(o.average_window, 5);
  EXPECT_EQ(o.control_points, 25);
}

TEST(SmoothingOptionsTest, Validate) {
  SmoothingOptions o;
  o.median_window = 8;
  EXPECT_NE(o.Validate().message().find("median_window"), std::string::npos);
  o = SmoothingOptions();
  o.average_window = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = SmoothingOptions();
  o.max_sample_spacing_m = 0.1;
  EXPECT_NE(o.Validate().message().find("max_sample_spacing_m"), std::string::npos);
  o = SmoothingOptions();
  o.control_points = 1;
  EXPECT_FALSE(o.Validate().ok());
  o = SmoothingOptions();
  o.samples = 2;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(SmoothingTest, MedianRemovesASpikeAndKeepsTheEnds) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < 30; ++k) p.emplace_back(0.001 * k, 0, 0);
  p[10].y() = 0.01;  // one outlier
  const auto m = MedianFilter(p, 9);
  EXPECT_NEAR(m[10].y(), 0, 1e-15);
  EXPECT_EQ(m.front(), p.front());
  EXPECT_EQ(m.back(), p.back());
  const auto a = MovingAverage(p, 5);
  EXPECT_NEAR(a[10].y(), 0.002, 1e-12);  // (4.18): the spike spread over 5
  EXPECT_NEAR(a[10].x(), 0.010, 1e-12);  // centred: no shift along the strand
  EXPECT_EQ(a.front(), p.front());
}

TEST(SmoothingTest, StraightLineStaysStraight) {
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k <= 40; ++k) line.push_back(Eigen::Vector3d(0.01, 0.08, 0.02) + 0.005 * k * Eigen::Vector3d(0.2, -1, 0.1).normalized());
  auto r = SmoothStrands(SmoothingOptions(), {ToStrand(line)});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->strands.size(), 1u);
  const auto out = ToPoints(r->strands[0]);
  ASSERT_EQ(out.size(), 25u);
  const Eigen::Vector3d dir = (line.back() - line.front()).normalized();
  for (const auto& q : out) EXPECT_LT((q - line.front()).cross(dir).norm(), 1e-6);  // float storage
  EXPECT_LT((out.front() - line.front()).norm(), 1e-6);
  EXPECT_LT((out.back() - line.back()).norm(), 1e-6);
}

TEST(SmoothingTest, ReducesNoise) {
  // A gentle arc (radius 0.5 m, 200 mm long) with 1 mm of noise per axis on 2.5 mm spaced points.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.001);
  auto truth = [](double s) { return Eigen::Vector3d(0.5 * std::cos(s / 0.5), -0.5 * std::sin(s / 0.5), 0); };
  std::vector<Eigen::Vector3d> noisy;
  for (double s = 0; s <= 0.2 + 1e-9; s += 0.0025) noisy.push_back(truth(s) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  auto distance = [&](const Eigen::Vector3d& q) {
    return std::abs((Eigen::Vector3d(q.x(), q.y(), 0)).norm() - 0.5) + std::abs(q.z());  // to the arc's circle
  };
  double before = 0, after = 0;
  for (const auto& q : noisy) before += distance(q) / double(noisy.size());
  auto r = SmoothStrands(SmoothingOptions(), {ToStrand(noisy)});
  ASSERT_TRUE(r.ok());
  const auto out = ToPoints(r->strands[0]);
  for (size_t k = 1; k + 1 < out.size(); ++k) after += distance(out[k]) / double(out.size() - 2);
  EXPECT_LT(after, 0.5 * before) << "before " << before << " after " << after;
  EXPECT_GT(r->summary.mean_rms_shift_m, 0);
}

// A long curly strand (a coil of 6 mm radius and 35 mm period, 110 mm long): the thesis's 30
// samples put the median's 9 points over a whole period and flatten the coil onto its axis;
// samples at most max_sample_spacing_m apart keep the filter windows short and the coil.
TEST(SmoothingTest, LongCoilKeepsItsCurls) {
  const double radius = 0.006, period = 0.035, pitch = 0.02;  // pitch: axial advance per turn
  const double turn_length = std::hypot(2 * std::numbers::pi * radius, pitch);
  auto coil = [&](double s) {
    const double a = 2 * std::numbers::pi * s / turn_length * (period / period);
    return Eigen::Vector3d(radius * std::cos(a), -pitch * a / (2 * std::numbers::pi), radius * std::sin(a));
  };
  std::vector<Eigen::Vector3d> pts;
  for (double s = 0; s <= 0.11 + 1e-9; s += 0.001) pts.push_back(coil(s));
  auto off_axis = [&](const Strand& st) {  // mean distance of the control points from the coil's axis
    double d = 0;
    for (const auto& q : ToPoints(st)) d += std::hypot(q.x(), q.z()) / double(st.points.size());
    return d;
  };
  SmoothingOptions thesis;
  thesis.max_sample_spacing_m = 0;
  auto flat = SmoothStrands(thesis, {ToStrand(pts)});
  auto kept = SmoothStrands(SmoothingOptions(), {ToStrand(pts)});
  ASSERT_TRUE(flat.ok() && kept.ok());
  EXPECT_LT(off_axis(flat->strands[0]), 0.5 * radius);
  EXPECT_GT(off_axis(kept->strands[0]), 0.8 * radius);
  EXPECT_EQ(kept->strands[0].points.size(), 25u);
}

TEST(SmoothingTest, ResampleGives25PointsEvenlyByArcLength) {
  std::vector<Eigen::Vector3d> p{{0, 0, 0}, {0.001, 0, 0}, {0.05, 0, 0}, {0.05, -0.07, 0}, {0.06, -0.07, 0}};  // uneven steps
  const auto q = ResampleByArcLength(p, 25);
  ASSERT_EQ(q.size(), 25u);
  const double step = PolylineLength(p) / 24;
  for (size_t i = 1; i < q.size(); ++i) {
    EXPECT_LE((q[i] - q[i - 1]).norm(), step + 1e-12);
  }
  // On a straight stretch the chord is the arc length.
  for (size_t i = 1; i < 8; ++i) EXPECT_NEAR((q[i] - q[i - 1]).norm(), step, 1e-12);
  EXPECT_EQ(q.front(), p.front());
  EXPECT_EQ(q.back(), p.back());
  // Through the stage: the output is 25 points evenly spaced along the smoothed curve.
  std::vector<Eigen::Vector3d> arc;
  for (int k = 0; k <= 60; ++k) arc.emplace_back(0.1 * std::sin(k * 0.02), -0.1 * (1 - std::cos(k * 0.02)) - 0.0002 * k * k, 0);
  auto r = SmoothStrands(SmoothingOptions(), {ToStrand(arc)});
  ASSERT_TRUE(r.ok());
  const auto out = ToPoints(r->strands[0]);
  ASSERT_EQ(out.size(), 25u);
  double lo = 1e9, hi = 0;
  for (size_t i = 1; i < out.size(); ++i) lo = std::min(lo, (out[i] - out[i - 1]).norm()), hi = std::max(hi, (out[i] - out[i - 1]).norm());
  // Chords of equal arcs on a smooth curve: equal up to the curve's change of curvature, which the
  // filters keep more of since their windows span a length (max_sample_spacing_m), not 1/30 of it.
  EXPECT_LT(hi / lo, 1.05);
}

TEST(SmoothingTest, DropsDegenerateStrands) {
  auto r = SmoothStrands(SmoothingOptions(), {ToStrand({{0, 0, 0}}), Strand{}, ToStrand({{0, 0, 0}, {0, -0.01, 0}})});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.dropped, 2u);
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->source[0], 2);
  EXPECT_FALSE(SmoothStrands(SmoothingOptions(), {ToStrand({{0, 0, 0}, {INFINITY, 0, 0}})}).ok());
}

}  // namespace
}  // namespace hair::strands
