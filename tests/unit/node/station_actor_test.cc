// The station actor against an inproc ROUTER standing in for the server, without a camera: the
// hello until welcomed, pings and heartbeats after, each handler, and a capture from a hand-filled
// frame ring. Also the plain Hello and Heartbeat builders.
#include "node/station_actor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <tuple>

#include <atomic>

#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/sim/rig.h"
#include "node/capture_job.h"
#include "node/devices/dslr_source.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kPeriodNs = 33'333'333;

TEST(StationActorOptions, DefaultsAreValid) { EXPECT_TRUE(StationActorOptions{}.Validate().ok()) << StationActorOptions{}.Validate().ToString(); }

TEST(StationActorOptions, BadFieldsAreNamed) {
  StationActorOptions o;
  o.station_id = 65;
  EXPECT_THAT(o.Validate().message(), HasSubstr("station id must be 1..64"));
  o = {};
  o.heartbeat_ms = 10;
  EXPECT_THAT(o.Validate().message(), HasSubstr("heartbeat_ms"));
  o = {};
  o.duplicate_retry_ms = 10;
  EXPECT_THAT(o.Validate().message(), HasSubstr("duplicate_retry_ms"));
  o = {};
  o.capture.frame_period_ns = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("frame_period_ns"));
}

Intrinsics K(int width) {
  Intrinsics k;
  k.width = width;
  k.height = 480;
  k.fx = k.fy = 500;
  return k;
}

TEST(Previews, AreAboutTheWidthAskedNearDepthBrightAndNoDepthBlack) {
  DepthImage d(640, 480);
  d.at(0, 0) = 800;   // near
  d.at(4, 0) = 2000;  // far
  // (8, 0) has no depth
  ColorImage p = DepthPreview(d, 160);
  ASSERT_EQ(p.width, 160);
  ASSERT_EQ(p.height, 120);
  EXPECT_GT(p.rgb[0], p.rgb[3]);  // the near pixel is brighter than the far one
  EXPECT_EQ(p.rgb[6] + p.rgb[7] + p.rgb[8], 0);
  ColorImage c(640, 480);
  c.rgb[3 * 4 + 1] = 200;  // green at (4, 0), the preview's (1, 0)
  ColorImage q = ColorPreview(c, 160);
  EXPECT_EQ(q.width, 160);
  EXPECT_EQ(q.rgb[3 + 1], 200);
}

TEST(MakeHello, ASimulatedStationNamesItsFourDevicesWithTheirFactoryIntrinsics) {
  StationDeviceInfo d;
  d.camera_uri = "hairsim://station/2";
  d.camera_serial = "SIM2";
  d.camera_name = "hair sim";
  d.sim_factory = StationDeviceInfo::Factory{K(640), K(641), K(4752), K(642)};
  d.dslr_driver = "sim";
  d.dslr_description = "simulated Canon 500D class, 20 mm";
  net::Hello h = MakeHello(2, "bench-2", d);
  EXPECT_EQ(h.station_id, 2);
  EXPECT_EQ(h.hostname, "bench-2");
  EXPECT_EQ(h.software_version, HAIR_VERSION);
  ASSERT_EQ(h.devices.size(), 4u);
  const net::DeviceKind kinds[] = {net::DeviceKind::kDepth, net::DeviceKind::kKinectRgb, net::DeviceKind::kDslr, net::DeviceKind::kIr};
  const int widths[] = {640, 641, 4752, 642};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(h.devices[i].kind, kinds[i]) << i;
    EXPECT_EQ(h.devices[i].factory_intrinsics.width, widths[i]) << i;
    EXPECT_EQ(h.devices[i].uri, "hairsim://station/2");
    EXPECT_EQ(h.devices[i].serial, "SIM2");
  }
  EXPECT_EQ(h.devices[2].driver, "sim");
  EXPECT_EQ(h.devices[2].model, "simulated Canon 500D class, 20 mm");
  EXPECT_EQ(h.devices[3].driver, "openni2");
  d.dslr_driver.clear();
  EXPECT_EQ(MakeHello(2, "bench-2", d).devices.size(), 3u);
}

TEST(MakeHello, ARealStationGetsNominalIntrinsicsAndItsStillCameraLast) {
  StationDeviceInfo d;
  d.camera_uri = "1d27/0601@1/4";
  d.camera_serial = "A00366";
  d.camera_name = "PS1080";
  d.dslr_driver = "gphoto2";
  d.dslr_description = "gphoto2: Canon EOS 500D at usb:001,004";
  net::Hello h = MakeHello(1, "station-1", d);
  ASSERT_EQ(h.devices.size(), 3u);
  EXPECT_EQ(h.devices[0].kind, net::DeviceKind::kDepth);
  EXPECT_EQ(h.devices[0].model, "PS1080");
  EXPECT_EQ(h.devices[0].factory_intrinsics, sim::NominalIrIntrinsics());
  EXPECT_EQ(h.devices[1].factory_intrinsics, sim::NominalRgbIntrinsics());
  EXPECT_EQ(h.devices[2].kind, net::DeviceKind::kDslr);
  EXPECT_EQ(h.devices[2].driver, "gphoto2");
  EXPECT_EQ(h.devices[2].model, "gphoto2: Canon EOS 500D at usb:001,004");
  EXPECT_EQ(h.devices[2].uri, "");
  EXPECT_EQ(h.devices[2].factory_intrinsics, sim::NominalDslrIntrinsics());
}

TEST(MakeHeartbeat, StateCameraAndClockInTheUnitsOfTheWire) {
  HeartbeatInputs in;
  in.station_id = 3;
  in.camera = {29.5, 40, 90, 7, "no frame within 1000 ms"};
  in.clock.valid = true;
  in.clock.offset_ns = 2.5e6;
  in.clock.drift = -1e-6;
  in.clock.min_round_trip_ns = 300e3;
  in.usb_events = {{true, 0x045e, 0x02ae, "045e:02ae Kinect camera", 12}};
  net::Heartbeat b = MakeHeartbeat(in);
  EXPECT_EQ(b.station_id, 3);
  EXPECT_EQ(b.state, net::StationState::kStreaming);
  EXPECT_EQ(b.fps, 29.5);
  EXPECT_EQ(b.buffer_fill, 40u);
  EXPECT_EQ(b.buffer_capacity, 90u);
  EXPECT_EQ(b.frames_dropped, 7u);
  EXPECT_EQ(b.last_error, "no frame within 1000 ms");
  EXPECT_DOUBLE_EQ(b.clock_offset_ms, 2.5);
  EXPECT_DOUBLE_EQ(b.clock_drift_ppm, -1.0);
  EXPECT_DOUBLE_EQ(b.clock_round_trip_ms, 0.3);
  EXPECT_EQ(b.usb_events, in.usb_events);
  in.settling = true;
  EXPECT_EQ(MakeHeartbeat(in).state, net::StationState::kStarting);
  in.capturing = true;  // a capture outranks settling
  EXPECT_EQ(MakeHeartbeat(in).state, net::StationState::kCapturing);
}

// A still camera that counts its shots and names each in its settings.
class CountingDslr : public DslrSource {
 public:
  explicit CountingDslr(std::atomic<int>* shots) : shots_(shots) {}
  Result<DslrStill> Capture() override {
    DslrStill s;
    HAIR_ASSIGN_OR_RETURN(s.jpeg, EncodeColorJpeg(ColorImage(16, 8)));
    s.width = 16;
    s.height = 8;
    s.settings = {{"shot", std::to_string(++*shots_)}};
    return s;
  }
  std::string Describe() const override { return "counting camera"; }

 private:
  std::atomic<int>* shots_;
};

// The server's side of an actor: an inproc ROUTER, and the actor turned while waiting for it.
class StationActorTest : public ::testing::Test {
 protected:
  StationActorTest() {
    static std::atomic<int> n{0};
    const std::string endpoint = "inproc://station-actor-" + std::to_string(n++);
    router_.bind(endpoint);
    zmq::socket_t dealer(ctx_, zmq::socket_type::dealer);
    dealer.set(zmq::sockopt::linger, 0);
    dealer.connect(endpoint);
    options_.station_id = 3;
    options_.hello_ms = 20;
    options_.heartbeat_ms = 50;
    options_.first_ping_ms = 20;
    options_.clock_ping_ms = 20;
    options_.duplicate_retry_ms = 400;
    options_.poll_ms = 2;
    StationParts parts;
    parts.hello.station_id = 3;
    parts.hello.hostname = "test";
    parts.ring = &ring_;
    parts.still = std::make_shared<StillCamera>(std::make_unique<CountingDslr>(&shots_), "sim");
    parts.camera_status = [this] { return CameraStatus{30, ring_.size(), ring_.capacity(), 0, ""}; };
    actor_ = std::make_unique<StationActor>(options_, std::move(parts), std::move(dealer));
  }
  // The next message of this payload type the server receives, turning the actor meanwhile.
  template <class T>
  std::optional<net::WireMessage> Next(int timeout_ms = 2000) {
    const int64_t until = MonotonicNs() + int64_t(timeout_ms) * 1'000'000;
    while (MonotonicNs() < until) {
      actor_->Turn();
      zmq::pollitem_t items[] = {{router_.handle(), 0, ZMQ_POLLIN, 0}};
      zmq::poll(items, 1, std::chrono::milliseconds(0));
      if (!(items[0].revents & ZMQ_POLLIN)) continue;
      auto r = net::Receive(router_, true, {});
      auto* m = std::get_if<net::WireMessage>(&r);
      if (!m) continue;
      peer_ = m->peer;
      if (std::holds_alternative<T>(m->message.payload)) return std::move(*m);
    }
    return std::nullopt;
  }
  void ToStation(net::Payload payload, uint64_t message_id = 1) {
    ASSERT_FALSE(peer_.empty()) << "the station has not said anything yet";
    ASSERT_TRUE(net::Send(router_, peer_, net::Message{message_id, 0, std::move(payload)}).ok());
  }
  void Welcome() {
    ASSERT_TRUE(Next<net::Hello>());
    ToStation(net::Welcome{3, "test server", 1000});
    for (int i = 0; i < 500 && !actor_->welcomed(); ++i) actor_->Turn();
    ASSERT_TRUE(actor_->welcomed());
  }
  // Welcomed, the clock known and the ring full: a 4-frame hair capture at the newest frame.
  net::CaptureCommand ReadyForACapture(const std::string& capture_id) {
    Welcome();
    SyncClock();
    net::CaptureCommand c;
    c.capture_id = capture_id;
    c.kind = net::CaptureKind::kHair;
    c.trigger_server_ns = FillRing();
    c.depth_frames = 4;
    return c;
  }
  // A clock sample with the server clock equal to the node clock and a 0.1 ms round trip.
  void SyncClock() {
    const int64_t t1 = MonotonicNs();
    actor_->OnClockPong({1, t1, t1 + 50'000, t1 + 50'000}, t1 + 100'000);
  }
  // Ten frames one period apart around a trigger a second ago, frame 3 10 ms before it.
  int64_t FillRing() {
    const int64_t trigger = MonotonicNs() - 1'000'000'000;
    for (int k = 0; k < 10; ++k) {
      RingFrame f;
      f.depth = DepthImage(8, 6);
      f.depth.data.assign(f.depth.data.size(), uint16_t(1000 + k));
      f.device_timestamp_us = uint64_t(k) * 33'333;
      f.node_time_ns = trigger - 3 * kPeriodNs - 10'000'000 + k * kPeriodNs;
      ring_.Push(std::move(f));
    }
    return trigger;
  }

  zmq::context_t ctx_{1};
  zmq::socket_t router_{ctx_, zmq::socket_type::router};
  std::string peer_;
  FrameRing ring_{90};
  StationActorOptions options_;
  std::atomic<int> shots_{0};  // before the actor, which holds the camera that counts into it
  std::unique_ptr<StationActor> actor_;
};

TEST_F(StationActorTest, SaysHelloUntilWelcomedThenPingsAndSendsHeartbeats) {
  auto hello = Next<net::Hello>();
  ASSERT_TRUE(hello);
  EXPECT_EQ(std::get<net::Hello>(hello->message.payload).hostname, "test");
  EXPECT_TRUE(Next<net::Hello>()) << "a station not yet welcomed says hello again";
  EXPECT_FALSE(Next<net::Heartbeat>(150)) << "no heartbeats before the welcome";
  ToStation(net::Welcome{3, "test server", 1000});
  auto ping = Next<net::ClockPing>();
  ASSERT_TRUE(ping);
  EXPECT_TRUE(actor_->welcomed());
  EXPECT_EQ(std::get<net::ClockPing>(ping->message.payload).station_id, 3);
  auto beat = Next<net::Heartbeat>();
  ASSERT_TRUE(beat);
  const auto& b = std::get<net::Heartbeat>(beat->message.payload);
  EXPECT_EQ(b.state, net::StationState::kStreaming);
  EXPECT_EQ(b.buffer_capacity, 90u);
  EXPECT_FALSE(Next<net::Hello>(150)) << "a welcomed station says no more hellos";
}

TEST_F(StationActorTest, ClockPongsMakeAnEstimateAndBackwardSamplesAreRefused) {
  EXPECT_FALSE(actor_->clock().valid);
  actor_->OnClockPong({1, 1'000'000, 6'000'000, 6'100'000}, 1'300'000);
  ASSERT_TRUE(actor_->clock().valid);
  // offset = ((6.0 - 1.0) + (6.1 - 1.3)) / 2 ms
  EXPECT_NEAR(actor_->clock().offset_ns, 4.9e6, 1.0);
  actor_->OnClockPong({2, 2'000'000, 7'000'000, 7'000'000}, 1'000'000);  // t4 before t1
  EXPECT_EQ(actor_->clock().samples, 1);
}

TEST_F(StationActorTest, ACaptureBeforeTheClockIsKnownIsRefusedAtOnce) {
  Welcome();
  net::CaptureCommand c;
  c.capture_id = "c1";
  c.depth_frames = 4;
  ToStation(c, 42);
  auto reply = Next<net::CaptureResult>();
  ASSERT_TRUE(reply);
  const auto& r = std::get<net::CaptureResult>(reply->message.payload);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "no clock estimate yet");
  EXPECT_EQ(r.capture_id, "c1");
  EXPECT_EQ(reply->message.reply_to, 42u);
  EXPECT_EQ(actor_->jobs_in_flight(), 0u);
}

TEST_F(StationActorTest, ACaptureRunsAsAJobAndItsReplyCarriesTheBlobs) {
  net::CaptureCommand c = ReadyForACapture("c2");
  ToStation(c, 43);
  auto reply = Next<net::CaptureResult>(5000);
  ASSERT_TRUE(reply);
  const auto& r = std::get<net::CaptureResult>(reply->message.payload);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.station_id, 3);
  EXPECT_EQ(reply->message.reply_to, 43u);
  ASSERT_EQ(r.frames.size(), 4u);
  EXPECT_EQ(r.frames[0].device_timestamp_us, 3u * 33'333);
  // The 0.1 ms round trip leaves the clock estimate within 0.05 ms of the truth.
  EXPECT_NEAR(double(r.max_skew_ns), 10e6, 0.1e6);
  ASSERT_EQ(r.blobs.size(), 2u);  // depth and its count; the frames have no colour
  ASSERT_EQ(reply->blobs.size(), 2u);
  EXPECT_EQ(r.blobs[0].name, "depth");
  EXPECT_EQ(reply->blobs[0].size(), r.blobs[0].size_bytes);
  EXPECT_EQ(actor_->jobs_in_flight(), 0u);
}

// The server sends a capture again when the node comes back on a new connection. A repeat, while
// the capture runs or after it, is answered with the same output and starts no second job.
TEST_F(StationActorTest, ARepeatedCaptureIsAnsweredWithTheSameOutputAndNoSecondJob) {
  net::CaptureCommand c = ReadyForACapture("c7");
  c.dslr = true;
  ToStation(c, 70);
  ToStation(c, 71);  // at once: the job may still be running, or done
  auto first = Next<net::CaptureResult>(5000);
  auto second = Next<net::CaptureResult>(5000);
  ASSERT_TRUE(first && second);
  EXPECT_EQ(first->message.reply_to, 70u);
  EXPECT_EQ(second->message.reply_to, 71u);
  ToStation(c, 72);  // after it: from the kept output
  auto third = Next<net::CaptureResult>(5000);
  ASSERT_TRUE(third);
  EXPECT_EQ(third->message.reply_to, 72u);
  for (const auto* r : {&*second, &*third}) {
    const auto& a = std::get<net::CaptureResult>(first->message.payload);
    const auto& b = std::get<net::CaptureResult>(r->message.payload);
    EXPECT_TRUE(b.ok) << b.error;
    EXPECT_EQ(b.capture_id, "c7");
    EXPECT_EQ(b.frames.size(), a.frames.size());
    EXPECT_EQ(r->blobs, first->blobs) << "a repeat carries the same frames";
    EXPECT_EQ(b.dslr_settings.at("shot"), "1") << "a repeat carries the still taken at T";
  }
  EXPECT_EQ(shots_.load(), 1) << "one still for the three commands";
  EXPECT_FALSE(Next<net::CaptureResult>(500)) << "one answer per command";
  EXPECT_EQ(actor_->jobs_in_flight(), 0u);
}

// A command no capture can satisfy is refused at once, with its reason, and starts no job:
// before, a trigger an hour ahead held a job (and its still) for an hour, and one at INT64_MAX
// overflowed the job's arithmetic.
TEST_F(StationActorTest, ACommandWithAnImpossibleTriggerOrFrameCountIsRefusedAtOnce) {
  Welcome();
  SyncClock();
  const int64_t now = MonotonicNs();  // the server clock equals the node clock here
  const std::vector<std::tuple<int64_t, uint32_t, std::string>> cases = {
      {now + 3600'000'000'000LL, 4, "3600."},
      {INT64_MAX, 4, "trigger lies"},
      {INT64_MIN, 4, "trigger lies"},
      {now - 10'000'000'000LL, 4, "-10."},
      {now, 1'000'000'000u, "asks for 1000000000 depth frames; the ring holds 90"},
  };
  uint64_t id = 50;
  for (const auto& [trigger, frames, expected] : cases) {
    net::CaptureCommand c;
    c.capture_id = "c" + std::to_string(id);
    c.trigger_server_ns = trigger;
    c.depth_frames = frames;
    ToStation(c, id);
    auto reply = Next<net::CaptureResult>();
    ASSERT_TRUE(reply);
    const auto& r = std::get<net::CaptureResult>(reply->message.payload);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(reply->message.reply_to, id);
    EXPECT_NE(r.error.find(expected), std::string::npos) << r.error;
    EXPECT_EQ(actor_->jobs_in_flight(), 0u) << "no job for " << r.error;
    ++id;
  }
  // A trigger within the bounds still runs.
  net::CaptureCommand ok;
  ok.capture_id = "fine";
  ok.trigger_server_ns = FillRing();
  ok.depth_frames = 4;
  ToStation(ok, 99);
  auto reply = Next<net::CaptureResult>(5000);
  ASSERT_TRUE(reply);
  EXPECT_TRUE(std::get<net::CaptureResult>(reply->message.payload).ok) << std::get<net::CaptureResult>(reply->message.payload).error;
}

TEST_F(StationActorTest, AVersionMismatchRefusesTheStationForGood) {
  ASSERT_TRUE(Next<net::Hello>());
  ToStation(net::Reject{net::RejectReason::kVersionMismatch, "protocol 1 expected"});
  for (int i = 0; i < 500 && !actor_->refused(); ++i) actor_->Turn();
  ASSERT_TRUE(actor_->refused());
  std::atomic<bool> stop{false};
  Status s = actor_->Run(stop);  // returns at once
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(s.message(), HasSubstr("the server refused station 3: protocol 1 expected"));
}

TEST_F(StationActorTest, ADuplicateStationWaitsBeforeItsNextHello) {
  ASSERT_TRUE(Next<net::Hello>());
  actor_->OnReject({net::RejectReason::kDuplicateStation, "station 3 is already connected"}, 0);
  const int64_t t0 = MonotonicNs();
  ASSERT_TRUE(Next<net::Hello>(2000));
  // 400 ms, less the poll time of the turn that saw it due.
  EXPECT_GE(MonotonicNs() - t0, 380'000'000);
  EXPECT_FALSE(actor_->welcomed());
}

TEST_F(StationActorTest, OtherRejectsMakeAWelcomedStationSayHelloAgain) {
  Welcome();
  actor_->OnReject({net::RejectReason::kUnauthorized, "who are you"}, 0);
  EXPECT_FALSE(actor_->welcomed());
  EXPECT_TRUE(Next<net::Hello>());
  EXPECT_FALSE(actor_->refused());
}

// After a cut link the node's queued messages reach the server on its new connection before its
// hello, and each is refused; the hello that follows is welcomed. Those refusals must not undo the
// welcome, or every one of them starts another hello (seen under ThreadSanitizer: a station
// flapping for seconds between hello and refusal while a capture went unanswered).
TEST_F(StationActorTest, ARefusalOfAMessageSentBeforeTheHelloLeavesTheWelcome) {
  auto hello = Next<net::Hello>();
  ASSERT_TRUE(hello);
  const uint64_t hello_id = hello->message.message_id;
  ToStation(net::Welcome{3, "test server", 1000});
  for (int i = 0; i < 500 && !actor_->welcomed(); ++i) actor_->Turn();
  ASSERT_TRUE(actor_->welcomed());
  // A message the server refuses after the hello: the server has forgotten the station.
  auto beat = Next<net::Heartbeat>();
  ASSERT_TRUE(beat);
  ASSERT_GT(beat->message.message_id, hello_id);
  actor_->OnReject({net::RejectReason::kUnspecified, "unknown station: say Hello first"}, beat->message.message_id);
  EXPECT_FALSE(actor_->welcomed());
  auto again = Next<net::Hello>();
  ASSERT_TRUE(again);
  ASSERT_GT(again->message.message_id, beat->message.message_id);
  ToStation(net::Welcome{3, "test server", 1000});
  for (int i = 0; i < 500 && !actor_->welcomed(); ++i) actor_->Turn();
  ASSERT_TRUE(actor_->welcomed());
  // A second refusal of that heartbeat, sent before the new hello, arrives after its welcome.
  actor_->OnReject({net::RejectReason::kUnspecified, "unknown station: say Hello first"}, beat->message.message_id);
  EXPECT_TRUE(actor_->welcomed()) << "a refusal of message " << beat->message.message_id << ", sent before hello "
                                  << again->message.message_id << ", undid the welcome";
  EXPECT_FALSE(actor_->refused());
}

TEST_F(StationActorTest, UnexpectedMessagesAndGarbageAreDroppedAndTheStationCarriesOn) {
  Welcome();
  ToStation(net::Heartbeat{});
  ASSERT_TRUE(net::SendSerialized(router_, peer_, "not an envelope").ok());
  for (int i = 0; i < 50; ++i) actor_->Turn();
  EXPECT_TRUE(actor_->welcomed());
  EXPECT_FALSE(actor_->refused());
  EXPECT_TRUE(Next<net::Heartbeat>());
}

}  // namespace
}  // namespace hair::node
