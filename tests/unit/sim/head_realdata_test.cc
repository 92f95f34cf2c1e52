// The ICT-FaceKit head mesh as the simulator's head.
#include <gtest/gtest.h>

#include "common/io/hair_format.h"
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

// The 100 real strands of a CT2Hair subset become the guides of a full head of hair.
TEST(PlacedHair, HundredRealStrandsBecomeAFullHead) {
  auto file = testing::TestDataFile("hair/Bangs_100.hair");
  if (file.empty()) GTEST_SKIP() << testing::TestDataMissing("hair/Bangs_100.hair");
  auto strands = ReadStrandFile(file);
  ASSERT_TRUE(strands.ok()) << strands.status().ToString();
  ASSERT_EQ(strands->size(), 100u);
  auto head = MakeHead({});
  ASSERT_TRUE(head.ok());
  PlaceHairOptions o;     // millimetres; the default 200 children per guide
  o.file_up = {1, 0, 0};  // CT2Hair: +X up, the face towards -Y (see Bangs_head.ply)
  o.file_front = {0, -1, 0};
  auto hair = PlaceHair(*head, *strands, o);
  ASSERT_TRUE(hair.ok()) << hair.status().ToString();
  const size_t n = 100u * (1 + size_t(o.children_per_guide));
  ASSERT_EQ(hair->strands.size(), n);
  EXPECT_GE(n, 20000u);
  ASSERT_EQ(hair->guide.size(), n);
  ASSERT_EQ(hair->clump.size(), n);
  ASSERT_EQ(hair->strand_albedo.size(), n);
  std::vector<int> children(100, 0);
  for (size_t i = 0; i < n; ++i) {
    if (i < 100) {
      EXPECT_EQ(hair->guide[i], -1);
      // A guide keeps its file points, one for one.
      EXPECT_EQ(hair->strands[i].points.size(), (*strands)[i].points.size());
      continue;
    }
    ASSERT_GE(hair->guide[i], 0) << i;
    ASSERT_LT(hair->guide[i], 100) << i;
    EXPECT_EQ(hair->clump[i], hair->guide[i]);
    ++children[size_t(hair->guide[i])];
    const auto& r = hair->strands[i].points[0];
    // Children root on the scalp.
    Eigen::Vector3d q = (Eigen::Vector3d(r[0], r[1], r[2]) - head->centre_m).cwiseQuotient(head->semi_axes_m);
    EXPECT_NEAR(q.norm(), 1.0, 0.01);
  }
  // The strands that root on the scalp lead the clumps. Many CT2Hair strands are fragments that
  // start low on the wig, so their first point lands on the face or neck: 71 of the 100 lead one.
  EXPECT_GT(std::count_if(children.begin(), children.end(), [](int c) { return c > 0; }), 60);
  // Hair hangs: the tips are below the roots on average.
  double dy = 0;
  for (const auto& s : hair->strands) dy += s.points.back()[1] - s.points.front()[1];
  EXPECT_LT(dy / double(n), -0.03);
  // Placing is deterministic.
  auto again = PlaceHair(*head, *strands, o);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->strands[12345].points, hair->strands[12345].points);
}

}  // namespace
}  // namespace hair::sim
