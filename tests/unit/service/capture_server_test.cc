// The capture server as an actor on real loopback sockets: stations registered, refused and
// answered; a capture from an operator to a station and into the session store.
#include "server/service/capture_server.h"

#include <gtest/gtest.h>

#include <future>

#include "common/codec/depth_codec.h"
#include "common/io/session_store.h"
#include "server/service/operator_client.h"
#include "tests/unit/service/live_server.h"

namespace hair::service {
namespace {

TEST(CaptureServerOptions, DefaultsAreValidOnceKeysOrInsecureAreChosen) {
  CaptureServerOptions o;
  EXPECT_NE(o.Validate().message().find("no keys"), std::string::npos) << "no keys and not insecure: the server must not start";
  o.insecure = true;
  EXPECT_TRUE(o.Validate().ok());
  o.insecure = false;
  o.keys_dir = "keys";
  EXPECT_TRUE(o.Validate().ok());
}

TEST(CaptureServerOptions, ThePartsOptionsComeFromTheServers) {
  CaptureServerOptions o;
  o.heartbeat_timeout_ms = 50;
  o.insecure = true;
  EXPECT_EQ(o.Validate().message(), "heartbeat_timeout_ms must be at least 100");
  o.heartbeat_timeout_ms = 1000;
  o.capture_timeout_ms = 700;
  o.expected_stations = {1, 2};
  EXPECT_EQ(o.capture().capture_timeout_ms, 700);
  EXPECT_EQ(o.capture().expected_stations, (std::vector<int>{1, 2}));
  EXPECT_EQ(o.registry().heartbeat_timeout_ms, 1000);
  EXPECT_EQ(o.jobs().calibration_root, o.calibration_root);
}

TEST(CaptureServer, AnEndpointThatCannotBeBoundIsAnError) {
  CaptureServerOptions o;
  o.insecure = true;
  o.station_endpoint = "tcp://no-such-host.invalid:1";
  CaptureServer server(o);
  Status st = server.Bind();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  EXPECT_NE(st.message().find("cannot bind tcp://no-such-host.invalid:1"), std::string::npos) << st.message();
}

TEST(CaptureServer, StationsAreWelcomedRefusedAndAnswered) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok()) << server.bound().ToString();
  HandStation first(server.stations()), second(server.stations()), stranger(server.stations());
  ASSERT_TRUE(first.Register(1, "left"));
  net::Hello again;
  again.station_id = 1;
  again.hostname = "right";
  second.Send(again);
  auto refused = second.Next();
  ASSERT_TRUE(std::holds_alternative<net::Reject>(refused.payload));
  EXPECT_EQ(std::get<net::Reject>(refused.payload).reason, net::RejectReason::kDuplicateStation);
  EXPECT_NE(std::get<net::Reject>(refused.payload).message.find("already connected from left"), std::string::npos);

  stranger.Send(net::Heartbeat{});
  auto unknown = stranger.Next();
  ASSERT_TRUE(std::holds_alternative<net::Reject>(unknown.payload));
  EXPECT_EQ(std::get<net::Reject>(unknown.payload).message, "unknown station: say Hello first");

  first.Send(net::ClockPing{1, 5, 123456});
  auto pong = first.Next();
  ASSERT_TRUE(std::holds_alternative<net::ClockPong>(pong.payload));
  const auto& p = std::get<net::ClockPong>(pong.payload);
  EXPECT_EQ(p.sequence, 5u);
  EXPECT_EQ(p.t1_node_ns, 123456);
  EXPECT_LE(p.t2_server_ns, p.t3_server_ns);
  EXPECT_EQ(pong.reply_to, 2u) << "the pong answers the ping";
}

TEST(CaptureServer, ACaptureGoesToTheStationAndIntoTheStore) {
  LiveServer server;
  ASSERT_TRUE(server.bound().ok()) << server.bound().ToString();
  HandStation station(server.stations());
  ASSERT_TRUE(station.Register(2, "station-pc-2"));
  OperatorClientOptions co;
  co.endpoint = server.operators();
  co.insecure = true;
  OperatorClient client(co);
  auto reply = std::async(std::launch::async, [&] { return client.Capture({"head", net::CaptureKind::kHair, 3, false}); });

  auto cmd = station.Next();
  ASSERT_TRUE(std::holds_alternative<net::CaptureCommand>(cmd.payload));
  const auto& c = std::get<net::CaptureCommand>(cmd.payload);
  EXPECT_EQ(c.depth_frames, 3u);
  EXPECT_FALSE(c.dslr);
  DepthImage depth(2, 2, 0.25e-3);
  depth.data = {1, 2, 3, 4};
  const std::vector<uint8_t> stream = EncodeDepthLossless(depth);
  net::CaptureResult r;
  r.capture_id = c.capture_id;
  r.station_id = 2;
  r.ok = true;
  r.depth_unit_m = 0.25e-3;
  r.max_skew_ns = 2'500'000;
  net::BlobInfo b;
  b.name = "depth";
  b.depth_codec = net::DepthCodec::kHairLossless;
  r.blobs = {b};
  station.Send(r, {std::string_view(reinterpret_cast<const char*>(stream.data()), stream.size())});

  auto answer = reply.get();
  ASSERT_TRUE(answer.ok()) << answer.status().message();
  EXPECT_EQ(answer->capture_id, c.capture_id);
  EXPECT_FALSE(answer->partial);
  ASSERT_EQ(answer->skews.size(), 1u);
  EXPECT_DOUBLE_EQ(answer->skews[0].max_skew_ms, 2.5);
  EXPECT_GT(answer->wire_bytes, stream.size());
  EXPECT_GT(answer->trigger_to_disk_s, -0.31) << "T is 300 ms after the request; the station answered before it";
  EXPECT_LT(answer->trigger_to_disk_s, 5.0);
  auto verify = VerifySession(answer->session_path);
  ASSERT_TRUE(verify.ok()) << verify.status().ToString();
  EXPECT_TRUE(verify->ok()) << verify->BriefReport();
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(answer->session_path) / "station-2" / "depth.png"));
}

}  // namespace
}  // namespace hair::service
