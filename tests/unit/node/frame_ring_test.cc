#include "node/frame_ring.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace hair::node {
namespace {

TEST(FrameRing, KeepsTheNewestFramesUpToItsCapacity) {
  FrameRing ring(3);
  for (int i = 0; i < 5; ++i) {
    RingFrame f;
    f.node_time_ns = i * 33'333'333LL;
    ring.Push(f);
  }
  EXPECT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring.pushed(), 5u);
  auto all = ring.Between(0, 1'000'000'000);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all.front().node_time_ns, 2 * 33'333'333LL);
  EXPECT_EQ(*ring.NewestTimeNs(), 4 * 33'333'333LL);
}

TEST(FrameRing, GivesBackTheFrameItLetsGoOfWithItsBuffers) {
  FrameRing ring(2);
  std::vector<const uint16_t*> buffers;
  for (int i = 0; i < 2; ++i) {
    RingFrame f;
    f.node_time_ns = i;
    f.depth = DepthImage(640, 480);
    buffers.push_back(f.depth.data.data());
    EXPECT_TRUE(ring.Push(std::move(f)).depth.data.empty()) << "nothing is let go of while the ring fills";
  }
  RingFrame third;
  third.node_time_ns = 2;
  RingFrame oldest = ring.Push(std::move(third));
  EXPECT_EQ(oldest.node_time_ns, 0);
  EXPECT_EQ(oldest.depth.data.data(), buffers[0]) << "the first frame's buffer, for the camera thread to read the next frame into";
  EXPECT_EQ(ring.size(), 2u);
  EXPECT_EQ(ring.Between(0, 10).front().node_time_ns, 1);

  // StampAndPush hands it on the same way.
  DeviceClockMapper mapper;
  RingFrame fourth, let_go;
  fourth.device_timestamp_us = 100;
  StampAndPush(mapper, ring, std::move(fourth), 1'000'000, &let_go);
  EXPECT_EQ(let_go.node_time_ns, 1);
  EXPECT_EQ(let_go.depth.data.data(), buffers[1]);
}

TEST(ChooseFrames, NearestToTheTriggerThenTheFollowingOnes) {
  std::vector<int64_t> t;
  for (int i = 0; i < 10; ++i) t.push_back(1'000'000'000LL + i * 33'333'333LL);
  // T falls 10 ms after frame 3: frame 3 is nearest, skew 10 ms.
  int64_t trigger = t[3] + 10'000'000;
  auto c = ChooseFrames(t, trigger, 4);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->indices, (std::vector<size_t>{3, 4, 5, 6}));
  EXPECT_EQ(c->skew_ns[0], 10'000'000);
  // The nearest frame is never more than half a period away when frames surround T.
  for (int64_t d = 0; d < 33'333'333; d += 1'000'000) EXPECT_LE(ChooseFrames(t, t[2] + d, 1)->skew_ns[0], 33'333'333 / 2 + 1);
  auto late = ChooseFrames(t, t[8], 4);
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.status().message().find("only 2 frames"), std::string::npos);
  EXPECT_FALSE(ChooseFrames({}, 0, 1).ok());
}

TEST(DeviceClockMapper, TracksTheSmallestReadDelay) {
  DeviceClockMapper m(30);
  // The device clock starts at 0 when the node clock reads 5 s; reads lag 2..12 ms.
  int64_t last = 0;
  for (int i = 0; i < 60; ++i) {
    uint64_t dev_us = uint64_t(i) * 33'333;
    int64_t host = 5'000'000'000LL + int64_t(dev_us) * 1000 + 2'000'000 + (i % 5) * 2'500'000;
    last = m.Map(dev_us, host);
  }
  // Mapped time = capture time + the 2 ms minimum lag.
  EXPECT_EQ(last, 5'000'000'000LL + 59LL * 33'333'000 + 2'000'000);
}

// The node clock steps 1 s ahead, then 1 s back, while frames stream.
TEST(DeviceClockMapper, FollowsAHostClockThatStepsAheadWithinTenFramesAndOneThatStepsBackAtOnce) {
  DeviceClockMapper m;
  auto frame = [](int i) { return uint64_t(i) * 33'333; };
  auto host = [&](int i, int64_t step_ns) { return 5'000'000'000LL + int64_t(frame(i)) * 1000 + 2'000'000 + (i % 3) * 1'000'000 + step_ns; };
  int i = 0;
  for (; i < 200; ++i) m.Map(frame(i), host(i, 0));
  int64_t mapped = 0;
  int late = 0;
  for (int k = 0; k < 30; ++k, ++i) {
    mapped = m.Map(frame(i), host(i, 1'000'000'000));
    if (mapped < 5'000'000'000LL + int64_t(frame(i)) * 1000 + 1'000'000'000) ++late;
  }
  EXPECT_EQ(m.steps(), 1);
  EXPECT_LE(late, 10) << "frames mapped onto the clock before its step";
  EXPECT_EQ(mapped, 5'000'000'000LL + int64_t(frame(i - 1)) * 1000 + 1'000'000'000 + 2'000'000);
  mapped = m.Map(frame(i), host(i, 0));
  EXPECT_EQ(mapped, 5'000'000'000LL + int64_t(frame(i)) * 1000 + 2'000'000 + (i % 3) * 1'000'000);
  EXPECT_EQ(m.steps(), 1);
}

TEST(DeviceClockMapper, AReaderStalledForAFewFramesIsNoStep) {
  DeviceClockMapper m;
  for (int i = 0; i < 100; ++i) m.Map(uint64_t(i) * 33'333, 5'000'000'000LL + int64_t(i) * 33'333'000 + 2'000'000);
  // A 300 ms stall: nine frames read late, the last one 300 ms after it was taken.
  for (int i = 100; i < 109; ++i) m.Map(uint64_t(i) * 33'333, 5'000'000'000LL + 109LL * 33'333'000 + 2'000'000);
  const int64_t next = m.Map(109 * 33'333, 5'000'000'000LL + 109LL * 33'333'000 + 3'000'000);
  EXPECT_EQ(m.steps(), 0);
  EXPECT_EQ(next, 5'000'000'000LL + 109LL * 33'333'000 + 2'000'000);
}

// The node clock steps 1 s back, then 1 s ahead, while frames stream into a 90-frame ring: after
// each step every frame in the ring sits at its device time on the new clock, so a trigger on the
// new clock finds the frames taken then, never ones from before the step.
TEST(StampAndPush, RestampsTheRingWhenTheNodeClockSteps) {
  DeviceClockMapper mapper;
  FrameRing ring(90);
  auto device_us = [](int i) { return uint64_t(i) * 33'333; };
  int64_t step_ns = 0;
  auto push = [&](int i) {
    RingFrame f;
    f.device_timestamp_us = device_us(i);
    return StampAndPush(mapper, ring, f, 5'000'000'000LL + int64_t(device_us(i)) * 1000 + 2'000'000 + (i % 3) * 1'000'000 + step_ns);
  };
  // Where frame i belongs on the node clock with the step in force now.
  auto node_ns = [&](int i) { return 5'000'000'000LL + int64_t(device_us(i)) * 1000 + 2'000'000 + step_ns; };
  int i = 0;
  for (; i < 201; ++i) EXPECT_EQ(push(i), 0u) << "no step yet, frame " << i;  // frame 201 is read with the least lag
  step_ns = -1'000'000'000;
  EXPECT_EQ(push(i++), 90u) << "the step back moves the 90 frames at once";
  for (const RingFrame& f : ring.Between(INT64_MIN, INT64_MAX)) {
    const int k = int(f.device_timestamp_us / 33'333);
    EXPECT_EQ(f.node_time_ns, node_ns(k)) << "frame " << k << " after the step back";
  }
  // A trigger 1 s before the newest frame on the new clock: the frames there are the 30 taken
  // then, not the last pre-step ones, which the old stamps put there.
  const auto around = ring.Between(node_ns(i - 31), node_ns(i - 30));
  ASSERT_EQ(around.size(), 2u);
  EXPECT_EQ(around.front().device_timestamp_us, device_us(i - 31));

  for (int k = 0; k < 100; ++k, ++i) push(i);
  step_ns = 0;
  size_t moved = 0;
  for (int k = 0; k < 30; ++k, ++i) moved += push(i);
  EXPECT_EQ(mapper.steps(), 1);
  EXPECT_EQ(moved, 90u) << "the step ahead moves the ring once, when the mapper restarts";
  for (const RingFrame& f : ring.Between(INT64_MIN, INT64_MAX)) {
    const int k = int(f.device_timestamp_us / 33'333);
    EXPECT_EQ(f.node_time_ns, node_ns(k)) << "frame " << k << " after the step ahead";
  }
}

TEST(StampAndPush, ReadJitterIsNoStep) {
  DeviceClockMapper mapper;
  FrameRing ring(90);
  size_t moved = 0;
  for (int i = 0; i < 300; ++i) {
    RingFrame f;
    f.device_timestamp_us = uint64_t(i) * 33'333;
    moved += StampAndPush(mapper, ring, f, 5'000'000'000LL + int64_t(f.device_timestamp_us) * 1000 + 2'000'000 + (i * 7 % 11) * 3'000'000);
  }
  EXPECT_EQ(moved, 0u);
}

}  // namespace
}  // namespace hair::node
