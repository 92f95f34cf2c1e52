// The ICT-FaceKit head mesh as the simulator's head.
#include <gtest/gtest.h>

#include "common/sim/hair_growth.h"
#include "common/sim/head.h"
#include "tests/support/test_data.h"

namespace hair::sim {
namespace {

TEST(HeadMesh, LoadsInMetresWithAScalpAndGrowsHair) {
  auto obj = testing::TestDataFile("head/generic_neutral_mesh.obj");
  if (obj.empty()) GTEST_SKIP() << testing::TestDataMissing("head/generic_neutral_mesh.obj");
  HeadOptions o;
  o.mesh_path = obj;
  auto head = MakeHead(o);
  ASSERT_TRUE(head.ok()) << head.status().ToString();
  EXPECT_EQ(head->mesh.vertices.size(), 11248u);  // skin only: eyes, teeth and lashes dropped
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = -lo;
  for (const auto& v : head->mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  // README: the skin spans 24.8 x 33.8 x 22.3 cm in centimetres; in metres now.
  EXPECT_NEAR(hi.x() - lo.x(), 0.2484, 0.002);
  EXPECT_NEAR(hi.y() - lo.y(), 0.3382, 0.002);
  EXPECT_NEAR(hi.z() - lo.z(), 0.2232, 0.002);
  double scalp = head->ScalpArea();
  EXPECT_GT(scalp, 0.02);  // a real scalp is 0.03..0.07 m^2
  EXPECT_LT(scalp, 0.09);
  HairOptions ho;
  ho.num_strands = 300;
  auto hair = GrowHair(*head, ho);
  ASSERT_TRUE(hair.ok());
  EXPECT_EQ(hair->strands.size(), 300u);
}

}  // namespace
}  // namespace hair::sim
