#include "common/geometry/depth.h"

#include <gtest/gtest.h>

namespace hair {
namespace {

TEST(TemporalFilter, AveragesOnlyNonZeroReadingsAndCountsThem) {
  std::vector<DepthImage> frames(3, DepthImage(2, 1));
  frames[0].data = {1000, 0};
  frames[1].data = {1003, 0};
  frames[2].data = {0, 1500};
  TemporalFilterResult r = TemporalFilter(frames);
  EXPECT_NEAR(r.mean_m[0], 1.0015, 1e-6);  // (1000 + 1003) / 2 mm, the zero is no reading
  EXPECT_EQ(r.count[0], 2);
  EXPECT_NEAR(r.mean_m[1], 1.5, 1e-6);
  EXPECT_EQ(r.count[1], 1);
  DepthImage q = QuantizeDepth(r, 1e-3);
  EXPECT_EQ(q.data[0], 1002);  // 1001.5 rounds half away from zero
  EXPECT_EQ(q.data[1], 1500);
  DepthImage fine = QuantizeDepth(r, 1e-4);
  EXPECT_EQ(fine.data[0], 10015);
}

// The session stores depth as 16-bit counts of kSessionDepthUnitM: a reading at the Kinect's far
// limit (10 m in far mode) keeps its value to the count, one beyond 16.4 m saturates instead of
// wrapping round to a near depth, and a reading nearer than half a count stays a reading.
TEST(QuantizeDepth, QuarterMillimetresReachTheKinectsRangeAndSaturateBeyond) {
  TemporalFilterResult r;
  r.width = 4, r.height = 1;
  r.mean_m = {10.0f, 20.0f, 0.0001f, 0.0f};
  r.count = {1, 1, 1, 0};
  DepthImage q = QuantizeDepth(r, kSessionDepthUnitM);
  EXPECT_EQ(q.unit_m, kSessionDepthUnitM);
  EXPECT_EQ(q.data[0], 40000);
  EXPECT_EQ(q.data[1], 65535);
  EXPECT_EQ(q.data[2], 1);
  EXPECT_EQ(q.data[3], 0);  // no reading
}

TEST(DepthToPoints, MarksHolesInvalid) {
  Intrinsics k;
  k.width = 2;
  k.height = 1;
  k.fx = k.fy = 500;
  k.cx = 0.5;
  k.cy = 0;
  DepthImage d(2, 1);
  d.data = {0, 2000};
  OrganizedPoints p = DepthToPoints(k, d);
  EXPECT_FALSE(p.valid[0]);
  ASSERT_TRUE(p.valid[1]);
  EXPECT_NEAR(p.points[1].x(), 0.5 * 2.0 / 500, 1e-7);
  EXPECT_NEAR(p.points[1].z(), 2.0, 1e-7);
}

}  // namespace
}  // namespace hair
