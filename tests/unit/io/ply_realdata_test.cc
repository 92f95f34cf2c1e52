// PLY reading on a real mesh: the mannequin head of the CT2Hair data in ../shared/data/hair
// (CC BY-NC, not shipped).
#include <gtest/gtest.h>

#include "common/io/ply.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

TEST(Ply, ReadsTheRealMannequinHead) {
  auto p = testing::TestDataFile("hair/Bangs_head.ply");
  if (p.empty()) GTEST_SKIP() << testing::TestDataMissing("hair/Bangs_head.ply");
  auto r = ReadPly(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GT(r->cloud.size(), 1000u);
  EXPECT_GT(r->triangles.size(), 1000u);
}

}  // namespace
}  // namespace hair
