// The simulated DSLR as a still camera: exposures of the station's view, fresh noise in each, and
// in a changing world the view of the world's current generation.
#include "node/devices/sim_dslr.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "node/devices/jpeg_info.h"
#include "tests/support/test_data.h"

namespace hair::node {
namespace {

Result<SimStationScene> Scene(const std::string& uri) {
  HAIR_ASSIGN_OR_RETURN(SimStationUri u, ParseSimStationUri(uri));
  return MakeSimStationScene(u);
}

TEST(SimDslr, ExposesTheStationsViewAtTheDslrsSizeWithFreshNoiseEachTime) {
  auto scene = Scene("hairsim://station/2?strands=10");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  SimDslr dslr(*scene);
  EXPECT_EQ(dslr.Describe(), "simulated Canon 500D class, 20 mm");
  auto a = dslr.Capture();
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  auto b = dslr.Capture();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(a->width, scene->station().dslr.width);
  EXPECT_EQ(a->height, scene->station().dslr.height);
  auto info = ReadJpegInfo(a->jpeg);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->width, a->width);
  EXPECT_EQ(info->height, a->height);
  EXPECT_NE(a->jpeg, b->jpeg) << "each exposure has its own noise";
  EXPECT_EQ(a->settings.at("model"), "simulated Canon 500D class, 20 mm");
  EXPECT_EQ(a->settings.at("iso"), "200");  // DslrSensorOptions::iso
  EXPECT_EQ(a->settings.at("aperture"), "f/8");
}

TEST(SimDslr, InAChangingWorldRendersTheViewOfEachNewGenerationAhead) {
  testing::ScopedTempDir dir("hair-sim-dslr");
  const std::string world = (dir.path() / "world.json").string();
  sim::SimWorld w;
  w.generation = 5;
  ASSERT_TRUE(sim::WriteSimWorld(world, w).ok());
  auto scene = Scene("hairsim://station/1?strands=10&world=" + world);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  SimDslr dslr(*scene);
  auto ready = [&](int64_t generation) {
    for (int i = 0; i < 600 && !dslr.ViewReadyFor(generation); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return dslr.ViewReadyFor(generation);
  };
  ASSERT_TRUE(ready(5));
  w.generation = 6;
  ASSERT_TRUE(sim::WriteSimWorld(world, w).ok());
  ASSERT_TRUE(ready(6));
  EXPECT_FALSE(dslr.ViewReadyFor(5));
  auto still = dslr.Capture();
  ASSERT_TRUE(still.ok()) << still.status().ToString();
  EXPECT_EQ(still->width, scene->station().dslr.width);
}

}  // namespace
}  // namespace hair::node
