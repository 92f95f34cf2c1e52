// The real CT2Hair strands in ../shared/data/hair (CC BY-NC, not shipped), checked against the figures its README lists.
#include <gtest/gtest.h>

#include <Eigen/Core>

#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

double Length(const Strand& s) {
  double l = 0;
  for (size_t i = 1; i < s.points.size(); ++i) l += (Eigen::Vector3f(s.points[i].data()) - Eigen::Vector3f(s.points[i - 1].data())).norm();
  return l;
}

TEST(BangsHair, HeaderCountsFirstPointAndSize) {
  auto p = testing::TestDataFile("hair/Bangs_100.hair");
  if (p.empty()) GTEST_SKIP() << testing::TestDataMissing("hair/Bangs_100.hair");
  auto bytes = ReadFileBytes(p);
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(bytes->size(), 14308u);  // 128 + 2*100 + 12*1165
  auto h = ParseHair(*bytes, p.string());
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_EQ(h->num_strands, 100u);
  EXPECT_EQ(h->num_points(), 1165u);
  EXPECT_EQ(h->arrays, 3u);
  EXPECT_FLOAT_EQ(h->default_thickness, 1.0f);
  EXPECT_NEAR(h->points[0], 164.708, 1e-3);
  EXPECT_NEAR(h->points[1], 171.292, 1e-3);
  EXPECT_NEAR(h->points[2], 187.976, 1e-3);
  std::vector<Strand> s = h->ToStrands();
  size_t min_pts = 1000, max_pts = 0;
  double min_len = 1e9, max_len = 0, sum = 0;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = -lo;
  for (const auto& st : s) {
    min_pts = std::min(min_pts, st.points.size());
    max_pts = std::max(max_pts, st.points.size());
    double l = Length(st);
    min_len = std::min(min_len, l);
    max_len = std::max(max_len, l);
    sum += l;
    for (const auto& q : st.points) {
      lo = lo.cwiseMin(Eigen::Vector3f(q.data()));
      hi = hi.cwiseMax(Eigen::Vector3f(q.data()));
    }
  }
  EXPECT_EQ(min_pts, 5u);
  EXPECT_EQ(max_pts, 21u);
  EXPECT_NEAR(min_len, 10.71, 0.01);
  EXPECT_NEAR(sum / s.size(), 81.70, 0.01);
  EXPECT_NEAR(max_len, 243.21, 0.01);
  EXPECT_NEAR(lo.x(), 11.855, 1e-3);
  EXPECT_NEAR(hi.z(), 204.862, 1e-3);
}

TEST(BangsHair, WriteBackIsByteIdentical) {
  auto p = testing::TestDataFile("hair/Bangs_100.hair");
  if (p.empty()) GTEST_SKIP() << testing::TestDataMissing("hair/Bangs_100.hair");
  auto bytes = ReadFileBytes(p);
  auto h = ParseHair(*bytes, p.string());
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(SerializeHair(*h), *bytes);
}

TEST(BangsHair, UscDataCopyHoldsTheSameStrands) {
  auto hp = testing::TestDataFile("hair/Bangs_100.hair");
  auto dp = testing::TestDataFile("hair/Bangs_100.data");
  if (hp.empty() || dp.empty()) GTEST_SKIP() << testing::TestDataMissing(hp.empty() ? "hair/Bangs_100.hair" : "hair/Bangs_100.data");
  auto a = ReadStrandFile(hp);
  auto b = ReadStrandFile(dp);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->size(), b->size());
  for (size_t i = 0; i < a->size(); ++i) {
    ASSERT_EQ((*a)[i].points.size(), (*b)[i].points.size()) << "strand " << i;
    for (size_t k = 0; k < (*a)[i].points.size(); ++k)
      for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ((*a)[i].points[k][c], (*b)[i].points[k][c]);
  }
}

}  // namespace
}  // namespace hair
