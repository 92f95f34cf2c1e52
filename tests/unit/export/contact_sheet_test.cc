#include "server/export/contact_sheet.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "common/sim/sim_session.h"
#include "tests/support/test_data.h"

namespace hair {
namespace {

TEST(ContactSheetOptions, DefaultsAreValid) {
  EXPECT_TRUE(ContactSheetOptions{}.Validate().ok());
  ContactSheetOptions o;
  o.depth_far_m = o.depth_near_m;
  EXPECT_NE(o.Validate().message().find("depth_near_m < depth_far_m"), std::string::npos);
  o = {};
  o.tile_height_px = 4;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(ContactSheet, OneRowPerStationThreeTilesWithDslr) {
  testing::ScopedTempDir tmp;
  sim::RigOptions ro;
  ro.num_stations = 2;
  auto rig = sim::MakeRig(ro);
  sim::Scene scene = sim::MakeStudio();
  scene.head = *sim::MakeHead({});
  sim::HairOptions ho;
  ho.num_strands = 300;
  scene.hair = *sim::GrowHair(*scene.head, ho);
  sim::SimCaptureOptions o;
  o.out = tmp.path();
  o.render.depth_frames = 1;
  auto r = sim::WriteSimCapture(*rig, scene, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ContactSheetOptions co;
  co.tile_height_px = 120;
  auto s = WriteContactSheet(r->session_dir, tmp.path() / "sheet.png", co);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->stations, 2);
  cv::Mat png = cv::imread((tmp.path() / "sheet.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.rows, 240);
  EXPECT_EQ(png.cols, 160 + 160 + 180);  // 4:3 depth and RGB, 3:2 DSLR at 120 px high
  EXPECT_FALSE(WriteContactSheet(tmp.path(), tmp.path() / "x.png", co).ok());
}

}  // namespace
}  // namespace hair
