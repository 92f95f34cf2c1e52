// The capture job from a hand-filled frame ring, without a camera: which frames it chooses around
// T, the filtered depth and the reply it builds, and the failures it reports as data.
#include "node/capture_job.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/geometry/depth.h"
#include "common/sim/sim_world.h"
#include "tests/support/test_data.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kPeriodNs = 33'333'333;

// A clock estimate with the server clock equal to the node clock.
ClockEstimate SameClock() {
  ClockEstimate c;
  c.valid = true;
  return c;
}

// Frame k of the ring: depth k+1 mm everywhere but pixel 0, which only the even frames see.
RingFrame Frame(int k, int64_t node_ns) {
  RingFrame f;
  f.depth = DepthImage(8, 6, 1e-3);
  for (auto& d : f.depth.data) d = uint16_t(1000 + k);
  if (k % 2) f.depth.data[0] = 0;
  f.color = ColorImage(4, 3);
  f.color.rgb.assign(f.color.rgb.size(), uint8_t(10 * k));
  f.device_timestamp_us = uint64_t(5'000'000 + k * 33'333);
  f.node_time_ns = node_ns;
  return f;
}

// A still camera that returns a small JPEG of its own, or an error.
class FakeDslr : public DslrSource {
 public:
  explicit FakeDslr(bool works = true) : works_(works) {}
  Result<DslrStill> Capture() override {
    if (!works_) return Status(StatusCode::kIoError, "the shutter is stuck");
    DslrStill s;
    HAIR_ASSIGN_OR_RETURN(s.jpeg, EncodeColorJpeg(ColorImage(16, 8)));
    s.width = 16;
    s.height = 8;
    s.settings = {{"iso", "200"}};
    return s;
  }
  std::string Describe() const override { return "fake camera"; }

 private:
  bool works_;
};

class CaptureJobTest : public ::testing::Test {
 protected:
  // Ten frames one period apart; T falls 10 ms after frame 3, a second ago.
  void SetUp() override {
    trigger_ns_ = MonotonicNs() - 1'000'000'000;
    for (int k = 0; k < 10; ++k) ring_.Push(Frame(k, trigger_ns_ - 3 * kPeriodNs - 10'000'000 + k * kPeriodNs));
    job_.command.capture_id = "c1";
    job_.command.kind = net::CaptureKind::kHair;
    job_.command.trigger_server_ns = trigger_ns_;
    job_.command.depth_frames = 4;
    job_.station_id = 2;
    job_.clock = SameClock();
    devices_.ring = &ring_;
  }
  const net::BlobInfo* Blob(const CaptureOutput& out, const std::string& name, std::string* bytes = nullptr) {
    for (size_t i = 0; i < out.result.blobs.size(); ++i)
      if (out.result.blobs[i].name == name) {
        if (bytes) *bytes = out.blobs[i];
        return &out.result.blobs[i];
      }
    return nullptr;
  }
  FrameRing ring_{90};
  int64_t trigger_ns_ = 0;
  CaptureJob job_;
  CaptureDevices devices_;
  CaptureJobOptions options_;
};

TEST(CaptureJobOptions, DefaultsAreValid) { EXPECT_TRUE(CaptureJobOptions{}.Validate().ok()) << CaptureJobOptions{}.Validate().ToString(); }

TEST(CaptureJobOptions, BadFieldsAreNamed) {
  CaptureJobOptions o;
  o.frame_period_ns = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("frame_period_ns"));
  o = {};
  o.late_frames_grace_ns = -1;
  EXPECT_THAT(o.Validate().message(), HasSubstr("late_frames_grace_ns"));
}

TEST_F(CaptureJobTest, ChoosesTheFrameNearestTAndTheOnesAfterIt) {
  CaptureOutput out = RunCaptureJob(options_, job_, devices_);
  const net::CaptureResult& r = out.result;
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.capture_id, "c1");
  EXPECT_EQ(r.station_id, 2);
  EXPECT_EQ(r.depth_unit_m, kSessionDepthUnitM);
  // Frame 3 is 10 ms before T, frame 4 23.3 ms after: frame 3 and the three after it.
  ASSERT_EQ(r.frames.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(r.frames[size_t(i)].kind, net::DeviceKind::kDepth);
    EXPECT_EQ(r.frames[size_t(i)].device_timestamp_us, uint64_t(5'000'000 + (3 + i) * 33'333));
  }
  EXPECT_EQ(r.max_skew_ns, 10'000'000);
  EXPECT_EQ(r.frames[0].skew_ns, 10'000'000);
  EXPECT_EQ(r.frames[1].skew_ns, kPeriodNs - 10'000'000);
  EXPECT_TRUE(r.dslr_settings.empty());
}

TEST_F(CaptureJobTest, TheReplyCarriesTheFilteredDepthItsCountAndTheColourOfTheFirstFrame) {
  CaptureOutput out = RunCaptureJob(options_, job_, devices_);
  ASSERT_TRUE(out.result.ok) << out.result.error;
  ASSERT_EQ(out.blobs.size(), out.result.blobs.size());
  std::string depth_bytes, count_bytes, rgb_bytes;
  const net::BlobInfo* depth = Blob(out, "depth", &depth_bytes);
  ASSERT_NE(depth, nullptr);
  EXPECT_EQ(depth->depth_codec, net::DepthCodec::kHairLossless);
  EXPECT_EQ(depth->media_type, "application/x-hair-depth");
  EXPECT_EQ(depth->size_bytes, depth_bytes.size());
  auto decoded = DecodeDepthLossless(std::vector<uint8_t>(depth_bytes.begin(), depth_bytes.end()), kSessionDepthUnitM);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  // Frames 3..6 read 1.003..1.006 m: the mean of all four is 1.0045 m, in quarter millimetres 4018;
  // pixel 0 has only frames 4 and 6 (1.005 m, 4020).
  EXPECT_EQ(decoded->at(1, 0), 4018);
  EXPECT_EQ(decoded->at(0, 0), 4020);
  ASSERT_NE(Blob(out, "depth_count", &count_bytes), nullptr);
  int w = 0, h = 0;
  auto count = DecodeGrayPng(std::vector<uint8_t>(count_bytes.begin(), count_bytes.end()), &w, &h);
  ASSERT_TRUE(count.ok()) << count.status().ToString();
  EXPECT_EQ(w, 8);
  EXPECT_EQ((*count)[0], 2);
  EXPECT_EQ((*count)[1], 4);
  const net::BlobInfo* rgb = Blob(out, "kinect_rgb", &rgb_bytes);
  ASSERT_NE(rgb, nullptr);
  EXPECT_EQ(rgb->width, 4u);
  auto colour = DecodeColor(std::vector<uint8_t>(rgb_bytes.begin(), rgb_bytes.end()));
  ASSERT_TRUE(colour.ok());
  EXPECT_EQ(colour->rgb[0], 30);  // frame 3's colour
  EXPECT_EQ(Blob(out, "dslr"), nullptr);
  EXPECT_EQ(Blob(out, "ir"), nullptr);
}

TEST_F(CaptureJobTest, TooFewFramesAfterTIsAFailedCaptureThatDescribesTheRing) {
  options_.late_frames_grace_ns = 1;
  job_.command.trigger_server_ns = trigger_ns_ + 5 * kPeriodNs;  // nearest frame 8: 2 of the 4 needed
  CaptureOutput out = RunCaptureJob(options_, job_, devices_);
  EXPECT_FALSE(out.result.ok);
  EXPECT_THAT(out.result.error, HasSubstr("only 2 frames"));
  EXPECT_THAT(out.result.error, HasSubstr("ring holds 10 frames"));
  EXPECT_TRUE(out.blobs.empty());
  EXPECT_EQ(out.result.capture_id, "c1");
}

TEST_F(CaptureJobTest, TheStillIsAddedWhenTheCommandAsksForIt) {
  devices_.still = std::make_shared<StillCamera>(std::make_unique<FakeDslr>(), "v4l2");
  CaptureOutput off = RunCaptureJob(options_, job_, devices_);
  EXPECT_EQ(Blob(off, "dslr"), nullptr);
  job_.command.dslr = true;
  CaptureOutput on = RunCaptureJob(options_, job_, devices_);
  ASSERT_TRUE(on.result.ok) << on.result.error;
  const net::BlobInfo* dslr = Blob(on, "dslr");
  ASSERT_NE(dslr, nullptr);
  EXPECT_EQ(dslr->media_type, "image/jpeg");
  EXPECT_EQ(dslr->width, 16u);
  EXPECT_EQ(on.result.dslr_settings.at("iso"), "200");
}

TEST_F(CaptureJobTest, AFailedStillFailsTheCaptureAndNamesTheCamera) {
  devices_.still = std::make_shared<StillCamera>(std::make_unique<FakeDslr>(false), "gphoto2");
  job_.command.dslr = true;
  CaptureOutput out = RunCaptureJob(options_, job_, devices_);
  EXPECT_FALSE(out.result.ok);
  EXPECT_THAT(out.result.error, HasSubstr("DSLR (fake camera)"));
  EXPECT_THAT(out.result.error, HasSubstr("the shutter is stuck"));
}

TEST_F(CaptureJobTest, ACalibrationCaptureAddsTheIrFrameOrSaysWhyNot) {
  job_.command.kind = net::CaptureKind::kCalibration;
  CaptureOutput none = RunCaptureJob(options_, job_, devices_);
  EXPECT_FALSE(none.result.ok);
  EXPECT_THAT(none.result.error, HasSubstr("calibration capture needs an IR frame"));
  devices_.capture_ir = [] { return Result<IrFrame>(IrFrame{std::vector<uint8_t>(6 * 4, 77), 6, 4}); };
  CaptureOutput out = RunCaptureJob(options_, job_, devices_);
  ASSERT_TRUE(out.result.ok) << out.result.error;
  const net::BlobInfo* ir = Blob(out, "ir");
  ASSERT_NE(ir, nullptr);
  EXPECT_EQ(ir->width, 6u);
  EXPECT_EQ(ir->media_type, "image/png");
}

TEST_F(CaptureJobTest, InAChangingWorldTheCameraMustShowTheWorldAtT) {
  testing::ScopedTempDir dir("hair-capture-job");
  const std::string path = (dir.path() / "world.json").string();
  sim::SimWorld w;
  w.generation = 3;
  ASSERT_TRUE(sim::WriteSimWorld(path, w).ok());
  int shown = 2;
  ChangingWorld world{path, [&shown] { return Result<int>(shown); }, {}};
  devices_.world = &world;
  CaptureOutput behind = RunCaptureJob(options_, job_, devices_);
  EXPECT_FALSE(behind.result.ok);
  EXPECT_THAT(behind.result.error, HasSubstr("the simulated world is at generation 3 but the camera still shows generation 2"));
  EXPECT_TRUE(world.Settling());
  shown = 3;
  EXPECT_FALSE(world.Settling());
  CaptureOutput caught_up = RunCaptureJob(options_, job_, devices_);
  EXPECT_TRUE(caught_up.result.ok) << caught_up.result.error;
  world.still_ready = [](int64_t generation) { return generation == 2; };
  EXPECT_TRUE(world.Settling());
}

TEST(RefusedCapture, SaysWhyAndWhichCapture) {
  net::CaptureCommand c;
  c.capture_id = "c9";
  net::CaptureResult r = RefusedCapture(c, 4, "no clock estimate yet");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.capture_id, "c9");
  EXPECT_EQ(r.station_id, 4);
  EXPECT_EQ(r.error, "no clock estimate yet");
}

}  // namespace
}  // namespace hair::node
