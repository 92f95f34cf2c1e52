// Clock sync against a node clock with a known, injected offset and drift.
#include "common/net/clock_sync.h"

#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <random>

namespace hair {
namespace {

// A node clock that runs `drift` fast and starts `offset_ns` ahead of the server clock.
struct SimulatedLink {
  double offset_ns, drift;
  std::mt19937_64 rng{11};
  int64_t Node(double server_ns) const { return int64_t(std::llround(server_ns * (1 + drift) + offset_ns)); }
  // One way: 150 us of wire and stack, an exponential queue (mean 400 us), and a 5 % chance of a
  // 5..40 ms stall, as on a busy LAN.
  double Delay() {
    std::exponential_distribution<double> queue(1.0 / 400e3);
    std::uniform_real_distribution<double> u(0, 1);
    double d = 150e3 + queue(rng);
    if (u(rng) < 0.05) d += 5e6 + 35e6 * u(rng);
    return d;
  }
  ClockSample Exchange(double server_now_ns) {
    ClockSample s;
    s.t1_node_ns = Node(server_now_ns);
    double arrive = server_now_ns + Delay();
    s.t2_server_ns = int64_t(arrive);
    s.t3_server_ns = int64_t(arrive + 30e3);
    s.t4_node_ns = Node(arrive + 30e3 + Delay());
    return s;
  }
};

TEST(ClockSync, DefaultsAreValid) { EXPECT_TRUE(ClockSyncOptions{}.Validate().ok()); }

TEST(ClockSync, RecoversInjectedOffsetAndDriftWithinHalfAMillisecond) {
  for (double drift_ppm : {0.0, 35.0, -80.0}) {
    SimulatedLink link{1234.567e6, drift_ppm * 1e-6};
    ClockEstimator est;
    double server = 5e9;
    for (int i = 0; i < 120; ++i, server += 1e9) ASSERT_TRUE(est.AddSample(link.Exchange(server)).ok());
    // Error at "now", in server time, for a node timestamp taken now.
    int64_t node_now = link.Node(server);
    double err_ns = double(est.NodeToServer(node_now)) - server;
    std::printf("injected offset 1234.567 ms, drift %+.0f ppm: offset error %.4f ms, drift estimate %+.2f ppm\n", drift_ppm, err_ns * 1e-6,
                -est.estimate().drift * 1e6);
    EXPECT_LT(std::abs(err_ns), 0.5e6) << "drift " << drift_ppm << " ppm: " << est.estimate().BriefReport();
    // A node clock that runs fast makes server - node fall as node time goes on.
    EXPECT_NEAR(est.estimate().drift * 1e6, -drift_ppm, 5.0) << est.estimate().BriefReport();
    // The inverse mapping agrees.
    EXPECT_NEAR(double(est.ServerToNode(est.NodeToServer(node_now))), double(node_now), 2.0);
  }
}

TEST(ClockSync, OneSampleGivesItsOwnOffset) {
  ClockEstimator est;
  ClockSample s{1000, 6000, 6100, 1300};  // 200 ns round trip, server 5000 ns ahead
  ASSERT_TRUE(est.AddSample(s).ok());
  EXPECT_TRUE(est.estimate().valid);
  EXPECT_DOUBLE_EQ(est.estimate().offset_ns, 0.5 * ((6000 - 1000) + (6100 - 1300)));
  EXPECT_DOUBLE_EQ(est.estimate().min_round_trip_ns, 200);
  EXPECT_EQ(est.estimate().drift, 0);
}

// A node clock that jumps 1 s ahead (or back) after a full window: without a restart the window's
// fit would mix the two offsets for the 64 samples it holds (32 s at one ping each 0.5 s).
TEST(ClockSync, AStepOfTheNodeClockRestartsTheWindowAtTheFirstSampleAfterIt) {
  for (double step_ns : {1e9, -1e9}) {
    SimulatedLink link{250e6, 20e-6};
    ClockEstimator est;
    double server = 5e9;
    for (int i = 0; i < 80; ++i, server += 0.5e9) ASSERT_TRUE(est.AddSample(link.Exchange(server)).ok());
    EXPECT_EQ(est.estimate().steps, 0) << "the link's stalls (5..40 ms one way) are not steps: " << est.estimate().BriefReport();
    link.offset_ns += step_ns;
    ASSERT_TRUE(est.AddSample(link.Exchange(server)).ok());
    EXPECT_EQ(est.estimate().steps, 1) << est.estimate().BriefReport();
    EXPECT_NEAR(est.estimate().last_step_ns, -step_ns, 50e6) << est.estimate().BriefReport();
    EXPECT_EQ(est.estimate().samples, 1);
    // Right after the step the estimate holds within that sample's own bound; ten samples on, as before it.
    const int64_t node_now = link.Node(server);
    EXPECT_LE(std::abs(double(est.NodeToServer(node_now)) - server), est.estimate().error_bound_ns + 1e3) << est.estimate().BriefReport();
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(est.AddSample(link.Exchange(server += 0.5e9)).ok());
    EXPECT_LT(std::abs(double(est.NodeToServer(link.Node(server))) - server), 0.5e6) << est.estimate().BriefReport();
    EXPECT_EQ(est.estimate().steps, 1);
    EXPECT_NE(est.estimate().BriefReport().find("1 clock step(s)"), std::string::npos) << est.estimate().BriefReport();
  }
}

// The same step with the restart out of reach: ten samples on, the window still fits the old and
// the new offset together.
TEST(ClockSync, WithoutTheRestartAStepLingersInTheWindow) {
  ClockSyncOptions o;
  o.step_threshold_ns = 1e15;
  SimulatedLink link{250e6, 20e-6};
  ClockEstimator est(o);
  double server = 5e9;
  for (int i = 0; i < 80; ++i, server += 0.5e9) ASSERT_TRUE(est.AddSample(link.Exchange(server)).ok());
  link.offset_ns += 1e9;
  for (int i = 0; i < 10; ++i, server += 0.5e9) ASSERT_TRUE(est.AddSample(link.Exchange(server)).ok());
  const double err_ns = double(est.NodeToServer(link.Node(server))) - server;
  std::printf("1 s step without the restart: offset error %.1f ms ten samples on\n", err_ns * 1e-6);
  EXPECT_GT(std::abs(err_ns), 100e6) << est.estimate().BriefReport();
  EXPECT_EQ(est.estimate().steps, 0);
}

TEST(ClockSync, ASampleDelayedOneWayIsNoStep) {
  ClockEstimator est;
  // 200 us round trips at offset 5 ms, then one whose return took 80 ms: its offset is 40 ms off,
  // within half its round trip.
  for (int64_t t = 1'000'000'000; t < 11'000'000'000; t += 500'000'000) ASSERT_TRUE(est.AddSample({t, t + 5'100'000, t + 5'100'000, t + 200'000}).ok());
  const int64_t t = 11'000'000'000;
  ASSERT_TRUE(est.AddSample({t, t + 5'100'000, t + 5'100'000, t + 80'200'000}).ok());
  EXPECT_EQ(est.estimate().steps, 0) << est.estimate().BriefReport();
  EXPECT_NEAR(est.estimate().offset_ns, 5e6, 1e3);
}

TEST(ClockSync, TimestampsRunningBackwardsAreRefused) {
  ClockEstimator est;
  EXPECT_FALSE(est.AddSample({1000, 5000, 4000, 2000}).ok());
  EXPECT_FALSE(est.AddSample({1000, 5000, 5100, 900}).ok());
  EXPECT_FALSE(est.AddSample({1000, 5000, 9000, 2000}).ok());  // held longer than the round trip
  EXPECT_FALSE(est.estimate().valid);
}

}  // namespace
}  // namespace hair
