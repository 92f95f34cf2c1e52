// The OpenNI2 camera's options. Opening and reading cameras runs against the simulated-station
// plugin in tests/integration/openni2_sim_test.cc.
#include "node/devices/openni2_camera.h"

#include <gtest/gtest.h>

namespace hair::node {
namespace {

TEST(OpenNiCameraOptions, DefaultsAreValid) {
  OpenNiCameraOptions o;
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  EXPECT_EQ(o.uri, "") << "the default is the first device OpenNI2 finds";
  EXPECT_TRUE(o.color);
}

}  // namespace
}  // namespace hair::node
