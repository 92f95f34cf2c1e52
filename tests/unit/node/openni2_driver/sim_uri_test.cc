#include "node/openni2_driver/sim_uri.h"

#include <gtest/gtest.h>

namespace hair::node {
namespace {

TEST(SimStationUri, ParsesStationAndParameters) {
  auto u = ParseSimStationUri("hairsim://station/3?strands=500&style=curly&rig_seed=7&fps=15");
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->station_id, 3);
  EXPECT_EQ(u->strands, 500);
  EXPECT_EQ(u->style, "curly");
  EXPECT_EQ(u->rig_seed, 7u);
  EXPECT_EQ(u->fps, 15);
  auto back = ParseSimStationUri(u->ToString());
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->strands, 500);
  EXPECT_EQ(ParseSimStationUri("hairsim://station/2")->num_stations, 4);
}

TEST(SimStationUri, RefusesWhatItCannotMeanWithAClearReason) {
  EXPECT_FALSE(ParseSimStationUri("/tmp/a.oni").ok());
  EXPECT_FALSE(ParseSimStationUri("hairsim://station/0").ok());
  EXPECT_FALSE(ParseSimStationUri("hairsim://station/5?stations=4").ok());
  auto bad = ParseSimStationUri("hairsim://station/1?colour=red");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("unknown key 'colour'"), std::string::npos);
  EXPECT_FALSE(ParseSimStationUri("hairsim://station/1?fps=1000").ok());
}

}  // namespace
}  // namespace hair::node
