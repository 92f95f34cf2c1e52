// The node's OpenNI2 path against the real OpenNI2 runtime, which loads our simulated-station
// driver plugin from its driver repository, and its own file driver for .oni playback.
#include <gtest/gtest.h>

#include <OpenNI.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <optional>

#include "common/core/clock.h"
#include "node/devices/openni2_camera.h"
#include "tests/support/test_data.h"

namespace hair::node {
namespace {

constexpr const char* kInstallHint =
    "the hair-rig OpenNI2 plugin is not in OpenNI2's driver repository; run `cmake --install build --component openni2-driver` "
    "(deploy/build.sh does)";

class OpenNi2Sim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setenv("HAIR_SIM_STATIONS", "1,3", 1); }
};

TEST_F(OpenNi2Sim, DriverAnnouncesTheConfiguredStations) {
  auto devices = ListOpenNiDevices();
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();
  std::vector<std::string> uris;
  for (const auto& d : *devices) uris.push_back(d.uri);
  ASSERT_NE(std::find(uris.begin(), uris.end(), "hairsim://station/1"), uris.end()) << kInstallHint;
  EXPECT_NE(std::find(uris.begin(), uris.end(), "hairsim://station/3"), uris.end());
}

TEST_F(OpenNi2Sim, OpensADeviceBySerialNumber) {
  auto cam = OpenNiCamera::Open({"serial:SIM20261213-3", true, true});
  ASSERT_TRUE(cam.ok()) << cam.status().ToString() << "; " << kInstallHint;
  EXPECT_EQ((*cam)->info().uri, "hairsim://station/3");
  EXPECT_EQ((*cam)->serial(), "SIM20261213-3");
  auto none = OpenNiCamera::Open({"serial:NO-SUCH-SERIAL", true, true});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("SIM20261213-1 (hairsim://station/1)"), std::string::npos) << none.status().ToString();
}

TEST_F(OpenNi2Sim, StreamsDepthAndColourAtThirtyFramesPerSecond) {
  auto cam = OpenNiCamera::Open({"hairsim://station/1?strands=400", true, true});
  ASSERT_TRUE(cam.ok()) << cam.status().ToString() << "; " << kInstallHint;
  EXPECT_EQ((*cam)->fps(), 30);
  EXPECT_FALSE((*cam)->depth_registered());  // the simulated device, like a raw Kinect, is unregistered
  EXPECT_EQ((*cam)->serial(), "SIM20261213-1");
  std::vector<DepthFrame> frames;
  for (int i = 0; i < 45; ++i) {
    auto f = (*cam)->ReadDepth();
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    frames.push_back(std::move(f).value());
  }
  const DepthFrame& last = frames.back();
  ASSERT_EQ(last.depth.width, 640);
  ASSERT_EQ(last.depth.height, 480);
  // Device timestamps advance by one frame period (33,333 us) per frame index.
  for (size_t i = 1; i < frames.size(); ++i) {
    int di = frames[i].frame_index - frames[i - 1].frame_index;
    ASSERT_GE(di, 1);
    double dt = double(frames[i].device_timestamp_us - frames[i - 1].device_timestamp_us);
    EXPECT_NEAR(dt / di, 1e6 / 30, 2.0);
  }
  // Whether a loaded station PC keeps up with 30 fps is a benchmark's question, not this test's.
  // The head is 1.2 m away, less its radius and hair: the centre of the image reads 1.05..1.2 m.
  std::vector<uint16_t> centre;
  for (int v = 220; v < 260; ++v)
    for (int u = 300; u < 340; ++u)
      if (last.depth.at(u, v)) centre.push_back(last.depth.at(u, v));
  ASSERT_GT(centre.size(), 1000u);
  std::nth_element(centre.begin(), centre.begin() + centre.size() / 2, centre.end());
  EXPECT_GT(centre[centre.size() / 2], 1050);
  EXPECT_LT(centre[centre.size() / 2], 1200);
  auto c = (*cam)->ReadColor();
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->color.width, 640);
}

TEST_F(OpenNi2Sim, RecordingPlaysBackIdenticalThroughTheFileDriver) {
  testing::ScopedTempDir tmp;
  const std::string oni = (tmp.path() / "station1.oni").string();
  // Keyed by device timestamp. The recording numbers frames afresh and counts time from its first
  // frame, so playback timestamps are the live ones less that of the first recorded frame.
  std::map<uint64_t, std::vector<uint16_t>> live;
  {
    auto cam = OpenNiCamera::Open({"hairsim://station/1?strands=300", false, true});
    ASSERT_TRUE(cam.ok()) << cam.status().ToString() << "; " << kInstallHint;
    ASSERT_TRUE((*cam)->ReadDepth().ok());
    ASSERT_TRUE((*cam)->StartRecording(oni).ok());
    for (int i = 0; i < 20; ++i) {
      auto f = (*cam)->ReadDepth();
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      live[f->device_timestamp_us] = f->depth.data;
    }
    (*cam)->StopRecording();
  }
  auto play = OpenNiCamera::Open({oni, false, false});
  ASSERT_TRUE(play.ok()) << play.status().ToString();
  int matched = 0, played = 0;
  std::optional<uint64_t> start_us;
  for (int i = 0; i < 60; ++i) {
    auto f = (*play)->ReadDepth(500);
    if (!f.ok()) break;  // end of the recording
    ++played;
    if (!start_us) {
      // The first recorded frame is one we read live: find it by its pixels.
      for (const auto& [ts, data] : live)
        if (data == f->depth.data && ts >= f->device_timestamp_us) start_us = ts - f->device_timestamp_us;
      ASSERT_TRUE(start_us.has_value()) << "the first played frame matches no frame read live";
    }
    auto it = live.find(f->device_timestamp_us + *start_us);
    if (it == live.end()) continue;
    ASSERT_EQ(f->depth.data, it->second) << "frame at " << f->device_timestamp_us << " us differs after playback";
    ++matched;
    if (matched == int(live.size())) break;
  }
  EXPECT_GE(played, 20);
  EXPECT_GE(matched, 18) << "of " << live.size() << " frames read live while recording";
}

}  // namespace
}  // namespace hair::node
