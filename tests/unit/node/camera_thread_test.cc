// The camera thread's options. The thread itself needs an OpenNI2 camera: the capture network
// tests (tests/integration) run it against the simulated-station plugin.
#include "node/camera_thread.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace hair::node {
namespace {

using ::testing::HasSubstr;

TEST(CameraThreadOptions, DefaultsAreValid) { EXPECT_TRUE(CameraThreadOptions{}.Validate().ok()) << CameraThreadOptions{}.Validate().ToString(); }

TEST(CameraThreadOptions, BadFieldsAreNamed) {
  CameraThreadOptions o;
  o.ring_frames = 7;
  EXPECT_THAT(o.Validate().message(), HasSubstr("ring_frames must be at least 8, got 7"));
  o = {};
  o.read_timeout_ms = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("read_timeout_ms"));
  o = {};
  o.realtime_priority = 100;
  EXPECT_THAT(o.Validate().message(), HasSubstr("realtime_priority must be 0..99"));
  o = {};
  o.station_id = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("station id"));
}

}  // namespace
}  // namespace hair::node
