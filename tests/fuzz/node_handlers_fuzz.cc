// Fuzz target: every handler of the node (node/station_actor.h) behind its wire. A welcomed
// station with a known clock and a ring of frames takes one message from the server's ROUTER,
// over a real inproc ZeroMQ socket, and turns until it has answered: welcome, reject, clock
// pong, capture command (which runs a capture job on the ring) or anything else. Every message
// the station sends back must be a well-formed envelope, and the station must stay able to
// answer a ping afterwards.
//
// Input: frames, each a little-endian u16 length and its bytes (the last one cut to what is
// left): the envelope, then the blobs. The server clock reads kServerNow (1000 s) at the start
// of each input, and the ring holds frames around it, so that a seed's trigger time means the
// same on every run.
#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "common/core/clock.h"
#include "common/net/wire.h"
#include "node/frame_ring.h"
#include "node/node_clock.h"
#include "node/station_actor.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace hair;
constexpr int64_t kServerNow = 1'000'000'000'000;
constexpr int64_t kPeriod = 33'333'333;
constexpr net::WireLimits kLimits{.max_envelope_bytes = 4096, .max_message_bytes = 65536, .max_blobs = 4};

struct Server {
  zmq::context_t context{1};
  zmq::socket_t router{context, zmq::socket_type::router};
  Server() {
    google::protobuf::SetLogHandler(nullptr);
    spdlog::set_level(spdlog::level::off);
    router.set(zmq::sockopt::linger, 0);
    router.bind("inproc://fuzz-node-handlers");
  }
};

node::StationActorOptions Options() {
  node::StationActorOptions o;
  o.station_id = 2;
  // One hello, one ping and one heartbeat at the start, then nothing of its own for a minute:
  // what the station sends during an input is its answer.
  o.hello_ms = 20, o.duplicate_retry_ms = 20, o.first_pings = 0, o.first_ping_ms = 20, o.clock_ping_ms = 60'000, o.heartbeat_ms = 60'000;
  o.poll_ms = 1;
  o.preview_ms = 0;
  o.limits = kLimits;
  // A job waits at most for 8 frames and a 50 ms lead, not the seconds a rig allows.
  o.capture.late_frames_grace_ns = 10'000'000;
  o.capture.max_trigger_lead_ns = 50'000'000;
  return o;
}

// The next message the station sends, turning it meanwhile; nullopt after timeout_ms.
std::optional<net::WireMessage> Next(Server& s, node::StationActor& actor, int timeout_ms) {
  const int64_t until = MonotonicNs() + int64_t(timeout_ms) * 1'000'000;
  while (MonotonicNs() < until) {
    actor.Turn();
    zmq::pollitem_t item{s.router.handle(), 0, ZMQ_POLLIN, 0};
    // libFuzzer's timeout alarm (SIGALRM) interrupts polls: that is no message.
    if (net::PollOrInterrupted(&item, 1, std::chrono::milliseconds(0)) < 1) continue;
    auto r = net::Receive(s.router, true, net::WireLimits{});
    auto* m = std::get_if<net::WireMessage>(&r);
    HAIR_FUZZ_CHECK(m != nullptr, "the station sent a malformed message: " + std::get<net::WireError>(r).status.ToString());
    return std::move(*m);
  }
  return std::nullopt;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Server server;
  const std::vector<std::string> frames = fuzz::SplitFrames(data, size, 6);
  if (frames.empty()) return 0;

  // A fresh station: a ring of 8 frames about kServerNow, the clock set so that the server
  // clock reads kServerNow now, and welcomed.
  node::FrameRing ring(8);
  const int64_t node_now = node::NodeClockNs();
  for (int k = 0; k < 8; ++k) {
    node::RingFrame f;
    f.depth = DepthImage(8, 6);
    f.depth.data.assign(f.depth.data.size(), uint16_t(900 + 10 * k));
    f.device_timestamp_us = uint64_t(k) * 33'333;
    f.node_time_ns = node_now - 5 * kPeriod + k * kPeriod;
    ring.Push(std::move(f));
  }
  zmq::socket_t dealer(server.context, zmq::socket_type::dealer);
  dealer.set(zmq::sockopt::linger, 0);
  dealer.connect("inproc://fuzz-node-handlers");
  node::StationParts parts;
  parts.hello.station_id = 2;
  parts.hello.hostname = "fuzz";
  parts.ring = &ring;
  parts.camera_status = [&ring] { return node::CameraStatus{30, ring.size(), ring.capacity(), 0, ""}; };
  node::StationActor actor(Options(), std::move(parts), std::move(dealer));
  auto hello = Next(server, actor, 2000);
  HAIR_FUZZ_CHECK(hello && std::holds_alternative<net::Hello>(hello->message.payload), "the station did not say hello");
  const std::string peer = hello->peer;
  HAIR_FUZZ_CHECK(net::Send(server.router, peer, net::Message{1, 0, net::Welcome{2, "fuzz server", 1000}}).ok(), "welcome not sent");
  for (int i = 0; i < 200 && !actor.welcomed(); ++i) actor.Turn();
  HAIR_FUZZ_CHECK(actor.welcomed(), "the station was not welcomed");
  const int64_t t1 = node::NodeClockNs();
  actor.OnClockPong({1, t1, kServerNow + 50'000, kServerNow + 50'000}, t1 + 100'000);

  // The input, as the server's message.
  std::vector<std::string_view> blobs(frames.begin() + 1, frames.end());
  HAIR_FUZZ_CHECK(net::SendSerialized(server.router, peer, frames[0], blobs).ok(), "inproc send failed");
  // What the station answers, until its capture jobs are done and it has been quiet for 5 ms.
  const int64_t give_up = MonotonicNs() + 3'000'000'000;
  while (MonotonicNs() < give_up) {
    auto m = Next(server, actor, 5);
    if (!m) {
      if (actor.jobs_in_flight() == 0) break;
      continue;
    }
    if (auto* r = std::get_if<net::CaptureResult>(&m->message.payload)) {
      HAIR_FUZZ_CHECK(r->station_id == 2, "a capture result for another station");
      HAIR_FUZZ_CHECK(r->ok || !r->error.empty(), "a failed capture without its reason");
      HAIR_FUZZ_CHECK(r->blobs.size() == m->blobs.size(), "a capture result whose blobs are not sent");
    }
  }
  HAIR_FUZZ_CHECK(actor.jobs_in_flight() == 0 || MonotonicNs() < give_up, "a capture job still runs 3 s after its command");
  // Still answering: a command it cannot take is refused at once.
  net::CaptureCommand probe;
  probe.capture_id = "probe";
  probe.trigger_server_ns = INT64_MAX;
  probe.depth_frames = 1;
  HAIR_FUZZ_CHECK(net::Send(server.router, peer, net::Message{2, 0, probe}).ok(), "probe not sent");
  // 5 s: CI runs this beside the daemons' integration tests, on two loaded cores.
  bool answered = false;
  std::string seen;
  while (!answered) {
    auto m = Next(server, actor, 5000);
    if (!m) break;
    seen += std::string(" ") + net::PayloadName(m->message.payload);
    answered = m->message.reply_to == 2 && std::holds_alternative<net::CaptureResult>(m->message.payload);
  }
  HAIR_FUZZ_CHECK(answered, "the station did not answer a capture command within 5 s after the input; it sent:" + seen);
  return 0;
}
