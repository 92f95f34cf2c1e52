// The station's options: what hair-node's flags may say.
#include "node/station.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace hair::node {
namespace {

using ::testing::HasSubstr;

// A station needs its keys (or --insecure): the defaults are valid once they are given.
TEST(StationOptions, DefaultsAreValidOnceTheKeysAreGiven) {
  StationOptions o;
  o.key_file = "station1.key";
  o.server_key_file = "server.pub";
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  StationOptions bench;
  bench.insecure = true;
  EXPECT_TRUE(bench.Validate().ok()) << bench.Validate().ToString();
}

TEST(StationOptions, MissingKeysSayHowToMakeThem) {
  Status s = StationOptions{}.Validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("--key STATION.key and --server-key SERVER.pub (hair-keys makes them)"));
}

TEST(StationOptions, BadFieldsAreNamed) {
  StationOptions o;
  o.insecure = true;
  o.dslr = "canon";
  EXPECT_THAT(o.Validate().message(), HasSubstr("dslr must be auto, sim, none, gphoto2[:PORT] or v4l2[:/dev/videoN], got 'canon'"));
  o.dslr = "gphoto2:usb:001,004";
  EXPECT_TRUE(o.Validate().ok());
  o.ring_frames = 4;
  EXPECT_THAT(o.Validate().message(), HasSubstr("ring_frames"));
  o.ring_frames = 90;
  o.station_id = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("station id must be 1..64, got 0"));
}

}  // namespace
}  // namespace hair::node
