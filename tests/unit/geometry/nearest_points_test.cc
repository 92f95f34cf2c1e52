#include "common/geometry/nearest_points.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace hair {
namespace {

std::vector<Eigen::Vector3f> RandomPoints(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& q : p) q = Eigen::Vector3f(u(rng), u(rng), u(rng));
  return p;
}

// Every query against a brute-force search over the same points.
TEST(NearestPoints, AgreesWithBruteForce) {
  const auto points = RandomPoints(2000, 1);
  const auto queries = RandomPoints(200, 2);
  const NearestPoints tree(points);
  ASSERT_EQ(tree.size(), points.size());
  std::vector<uint32_t> knn, within;
  for (const auto& q : queries) {
    std::vector<std::pair<float, uint32_t>> all;
    for (uint32_t i = 0; i < points.size(); ++i) all.push_back({(points[i] - q).squaredNorm(), i});
    std::sort(all.begin(), all.end());
    uint32_t index = 0;
    float dist2 = 0;
    ASSERT_TRUE(tree.Nearest(q, &index, &dist2));
    EXPECT_EQ(index, all[0].second);
    EXPECT_FLOAT_EQ(dist2, all[0].first);
    tree.KNearest(q, 16, &knn);
    ASSERT_EQ(knn.size(), 16u);
    for (size_t k = 0; k < 16; ++k) EXPECT_EQ(knn[k], all[k].second);
    const float r = 0.03f;
    tree.WithinRadius(q, r, &within);
    std::sort(within.begin(), within.end());
    std::vector<uint32_t> expected;
    for (const auto& [d2, i] : all)
      if (d2 < r * r) expected.push_back(i);
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(within, expected);
  }
}

TEST(NearestPoints, AnEmptyCloudFindsNothingAndKIsCappedAtTheSize) {
  const std::vector<Eigen::Vector3f> none;
  const NearestPoints empty(none);
  uint32_t index = 0;
  float dist2 = 0;
  EXPECT_FALSE(empty.Nearest(Eigen::Vector3f::Zero(), &index, &dist2));
  std::vector<uint32_t> out{1, 2};
  empty.KNearest(Eigen::Vector3f::Zero(), 4, &out);
  EXPECT_TRUE(out.empty());
  empty.WithinRadius(Eigen::Vector3f::Zero(), 1.f, &out);
  EXPECT_TRUE(out.empty());
  const auto three = RandomPoints(3, 3);
  const NearestPoints small(three);
  small.KNearest(Eigen::Vector3f::Zero(), 10, &out);
  EXPECT_EQ(out.size(), 3u);
}

}  // namespace
}  // namespace hair
