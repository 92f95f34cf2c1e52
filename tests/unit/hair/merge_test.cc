#include "server/hair/merge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "server/hair/spline.h"

namespace hair::strands {
namespace {

// A hanging strand from (x0, 0.08, z0), 150 mm long, 2 mm steps, a slight curve.
std::vector<Eigen::Vector3d> Hanging(double x0, double z0) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k <= 75; ++k) {
    const double s = 0.002 * k;
    p.emplace_back(x0 + 0.1 * s * s, 0.08 - s, z0 + 0.02 * s);
  }
  return p;
}

std::vector<Eigen::Vector3d> Noisy(std::vector<Eigen::Vector3d> p, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, sigma);
  for (auto& q : p) q += Eigen::Vector3d(n(rng), n(rng), n(rng));
  return p;
}

double MeanError(const std::vector<Eigen::Vector3d>& p, const std::vector<Eigen::Vector3d>& truth) {
  double sum = 0;
  for (const auto& q : p) {
    double best = 1e9;
    for (size_t k = 1; k < truth.size(); ++k) {
      const Eigen::Vector3d a = truth[k - 1], b = truth[k];
      const double f = std::clamp((q - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      best = std::min(best, (a + f * (b - a) - q).norm());
    }
    sum += best;
  }
  return sum / double(p.size());
}

TEST(MergeOptionsTest, DefaultsAreValid) { EXPECT_TRUE(MergeOptions().Validate().ok()); }

TEST(MergeOptionsTest, Validate) {
  MergeOptions o;
  o.min_overlap_share = 0;
  EXPECT_NE(o.Validate().message().find("min_overlap_share"), std::string::npos);
  o = MergeOptions();
  o.overlap_angle_deg = 120;
  EXPECT_FALSE(o.Validate().ok());
  o = MergeOptions();
  o.sample_step_m = 0;
  EXPECT_FALSE(o.Validate().ok());
}

// Two views see one strand with 0.7 mm of noise each (1.2 mm RMS in 3D): one strand comes out,
// from both views, and the average of the two is nearer the truth than either copy.
TEST(MergeViewsTest, DeduplicatesTwoNoisyCopies) {
  const auto truth = Hanging(0.0, 0.05);
  const auto a = Noisy(truth, 0.0007, 1), b = Noisy(truth, 0.0007, 2);
  auto r = MergeViews(MergeOptions(), {{ToStrand(a)}, {ToStrand(b)}});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->summary.duplicates_absorbed, 1u);
  EXPECT_EQ(r->summary.strands_seen_twice, 1u);
  ASSERT_EQ(r->sources[0].size(), 2u);
  EXPECT_NE(r->sources[0][0].view, r->sources[0][1].view);
  const double merged = MeanError(ToPoints(r->strands[0]), truth);
  EXPECT_LT(merged, 0.85 * std::min(MeanError(a, truth), MeanError(b, truth)));
  // Keep-longer keeps one copy as it was.
  MergeOptions keep;
  keep.duplicates = DuplicateMerge::kKeepLonger;
  auto k = MergeViews(keep, {{ToStrand(a)}, {ToStrand(b)}});
  ASSERT_TRUE(k.ok());
  ASSERT_EQ(k->strands.size(), 1u);
  const auto kept = ToPoints(k->strands[0]);
  EXPECT_TRUE(MeanError(kept, a) < 1e-6 || MeanError(kept, b) < 1e-6);
}

TEST(MergeViewsTest, KeepsTwoDifferentStrands) {
  const auto s1 = Noisy(Hanging(0.0, 0.05), 0.0005, 1), s2 = Noisy(Hanging(0.008, 0.05), 0.0005, 2);  // 8 mm apart
  // And a strand crossing s1 at right angles: near it at one point only.
  std::vector<Eigen::Vector3d> cross;
  for (int k = -30; k <= 30; ++k) cross.emplace_back(0.002 * k, 0.03, 0.05 + 0.02 * 0.05);
  auto r = MergeViews(MergeOptions(), {{ToStrand(s1)}, {ToStrand(s2), ToStrand(cross)}});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->strands.size(), 3u);
  EXPECT_EQ(r->summary.duplicates_absorbed, 0u);
}

TEST(MergeViewsTest, ComparesWithinAViewOnlyWhenAsked) {
  const auto t = Hanging(0.0, 0.05);
  const std::vector<std::vector<Strand>> one_view{{ToStrand(Noisy(t, 0.0005, 1)), ToStrand(Noisy(t, 0.0005, 2))}};
  auto r = MergeViews(MergeOptions(), one_view);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->strands.size(), 2u);
  MergeOptions o;
  o.within_view = true;
  auto w = MergeViews(o, one_view);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w->strands.size(), 1u);
}

// A shorter copy (the last 60 % of the strand, as a view that loses the root would see it) folds
// into the whole one.
TEST(MergeViewsTest, PartialCopyFoldsIntoTheLongerStrand) {
  const auto t = Hanging(0.0, 0.05);
  std::vector<Eigen::Vector3d> tail(t.begin() + 30, t.end());
  auto r = MergeViews(MergeOptions(), {{ToStrand(tail)}, {ToStrand(t)}});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->sources[0][0], (StrandSource{1, 0}));  // the longer one is kept
  EXPECT_EQ(r->sources[0][1], (StrandSource{0, 0}));
}

TEST(MergeViewsTest, DropsDegenerateAndRejectsNonFinite) {
  auto r = MergeViews(MergeOptions(), {{ToStrand({{0, 0, 0}, {0, 0, 0}}), Strand{}}});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.dropped, 2u);
  EXPECT_TRUE(r->strands.empty());
  EXPECT_FALSE(MergeViews(MergeOptions(), {{ToStrand({{0, 0, 0}, {0, NAN, 0}})}}).ok());
}

}  // namespace
}  // namespace hair::strands
