// Fuzz target: every handler of hair-server's capture service (server/service/capture_server.h)
// behind its wire. A fresh server, with its own session, calibration and reconstruction stores,
// serves on real ipc sockets; the input is one message from a station or an operator, and the
// server must answer the probes after it, write only sessions that verify, and send only
// well-formed messages.
//
// Input: a mode byte, then frames, each a little-endian u16 length and its bytes (the last one
// cut to what is left): the envelope, then the blobs. Modes (the byte modulo 4):
//   0  from station 1, which said hello and was welcomed;
//   1  from a station that has said nothing yet;
//   2  from an operator, with station 1 welcomed (a capture request reaches it);
//   3  station 1's answer to a real capture: the operator asks for a capture, station 1 gets the
//      command, and the input is its result. An envelope that parses as a capture result gets
//      the command's capture id, so that its blobs reach the session writer.
// After the input: station 1 answers any capture command it is sent with a failure (and, in
// mode 3, answers the capture if the input did not), a clock ping from the station side and a
// station list from the operator side must be answered within 5 s, and in mode 3 the capture's
// reply must come, with its session verifying by sha256 and a missing station's folder empty.
#include <google/protobuf/stubs/logging.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/core/clock.h"
#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/net/convert.h"
#include "common/net/wire.h"
#include "hair/v1/envelope.pb.h"
#include "server/service/capture_server.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace hair;
namespace fs = std::filesystem;

enum Mode { kStation = 0, kNewStation = 1, kOperator = 2, kCaptureAnswer = 3 };
constexpr uint64_t kProbeId = 900'001;
constexpr uint64_t kCaptureRequestId = 900'002;

zmq::context_t& Context() {
  static zmq::context_t context{1};
  return context;
}

zmq::socket_t Dealer(const std::string& endpoint) {
  zmq::socket_t s(Context(), zmq::socket_type::dealer);
  s.set(zmq::sockopt::linger, 0);
  s.connect(endpoint);
  return s;
}

// The next message on either socket within timeout_ms, and which socket it came on (0 or 1);
// nullopt when none came. What the server sends must be well-formed.
std::optional<std::pair<int, net::WireMessage>> Next(zmq::socket_t& a, zmq::socket_t& b, int timeout_ms) {
  const int64_t until = MonotonicNs() + int64_t(timeout_ms) * 1'000'000;
  while (MonotonicNs() < until) {
    zmq::pollitem_t items[] = {{a.handle(), 0, ZMQ_POLLIN, 0}, {b.handle(), 0, ZMQ_POLLIN, 0}};
    // libFuzzer's timeout alarm (SIGALRM) interrupts polls: that is no message.
    if (net::PollOrInterrupted(items, 2, std::chrono::milliseconds(5)) < 1) continue;
    const int k = (items[0].revents & ZMQ_POLLIN) ? 0 : 1;
    auto r = net::Receive(k == 0 ? a : b, false, net::WireLimits{});
    auto* m = std::get_if<net::WireMessage>(&r);
    HAIR_FUZZ_CHECK(m != nullptr, "the server sent a malformed message: " + std::get<net::WireError>(r).status.ToString());
    return std::pair(k, std::move(*m));
  }
  return std::nullopt;
}

net::Hello StationHello() {
  net::Hello h{.station_id = 1, .hostname = "fuzz-station-1", .software_version = "hair-node fuzz"};
  h.devices.push_back({net::DeviceKind::kDepth, "openni2", "sim://station/1", "A00361", "PS1080", {640, 480, 525, 525, 319.5, 239.5, {}}});
  return h;
}

net::CaptureResult Failed(const std::string& capture_id) {
  net::CaptureResult r;
  r.capture_id = capture_id;
  r.station_id = 1;
  r.error = "the fuzz station does not capture";
  return r;
}

// The input's envelope as station 1's answer to capture_id: the id set when it parses as a
// capture result, the bytes as they are otherwise. Sets *is_result.
std::string AsAnswerTo(const std::string& envelope, const std::string& capture_id, bool* is_result) {
  v1::Envelope e;
  *is_result = e.ParseFromString(envelope) && e.has_capture_result();
  if (!*is_result) return envelope;
  e.mutable_capture_result()->set_capture_id(capture_id);
  return e.SerializeAsString();
}

// The stores every server starts with, so that jobs can start: a hair session, a calibration
// session and a rig. Names the seeds use.
void FillStores(const fs::path& root) {
  for (const auto& [name, kind] : {std::pair{"20261213T183745Z-wig-a", "CAPTURE_KIND_HAIR"}, {"20261213T183700Z-calib-0", "CAPTURE_KIND_CALIBRATION"}}) {
    auto w = SessionWriter::Begin(root / "sessions", name);
    HAIR_FUZZ_CHECK(w.ok(), w.status().ToString());
    SessionManifest m;
    m.capture_id = "c-0";
    m.kind = kind;
    m.label = "wig-a";
    m.created_utc = "2026-12-13T18:37:45Z";
    m.stations.push_back({1, false, "no result"});
    HAIR_FUZZ_CHECK(w->Commit(m).ok(), "the template session was not written");
  }
  fs::create_directories(root / "calibrations");
  HAIR_FUZZ_CHECK(WriteFileAtomic(root / "calibrations" / "rig.yaml", std::string("stations: []\n")).ok(), "the template rig was not written");
}

// A fresh server in its own folder, serving on a thread until destroyed.
class Server {
 public:
  explicit Server(const fs::path& root) : root_(root) {
    std::error_code ec;
    fs::remove_all(root_, ec);
    fs::create_directories(root_);
    FillStores(root_);
    service::CaptureServerOptions o;
    o.station_endpoint = "ipc://" + (root_ / "stations").string();
    o.operator_endpoint = "ipc://" + (root_ / "operators").string();
    o.session_root = root_ / "sessions";
    o.calibration_root = root_ / "calibrations";
    o.reconstruction_root = root_ / "reconstructions";
    o.annotation_root = root_ / "annotations";
    // A reconstruct job that is started runs a program that fails at once.
    o.reconstruct_executable = "/bin/false";
    o.cancel_grace_s = 0.1;
    o.heartbeat_timeout_ms = 60'000;
    o.capture_timeout_ms = 500;
    o.trigger_margin_ms = 10;
    o.insecure = true;
    o.limits = {.max_envelope_bytes = 16384, .max_message_bytes = 1 << 20, .max_blobs = 8};
    server_ = std::make_unique<service::CaptureServer>(o, [](const std::vector<fs::path>&, const service::JobReporter&) {
      return Result<service::RigCalibrationOutput>(FailedPrecondition("the fuzz server calibrates nothing"));
    });
    HAIR_FUZZ_CHECK(server_->Bind().ok(), "the server did not bind in " + root_.string());
    stations_ = server_->bound_station_endpoint();
    operators_ = server_->bound_operator_endpoint();
    thread_ = std::thread([this] { server_->Run(stop_); });
  }
  // Stops the server, waking its poll with a message on waker (a socket connected to it).
  void Stop(zmq::socket_t& waker) {
    stop_ = true;
    (void)net::Send(waker, "", net::Message{kProbeId + 1, 0, net::ListStationsRequest{}});
    thread_.join();
  }
  ~Server() {
    if (thread_.joinable()) {
      stop_ = true;
      thread_.join();
    }
    server_.reset();
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  const std::string& stations() const { return stations_; }
  const std::string& operators() const { return operators_; }

 private:
  fs::path root_;
  std::unique_ptr<service::CaptureServer> server_;
  std::string stations_, operators_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// What a written session must hold: it verifies, and a station the manifest calls missing left
// no files.
void CheckSession(const std::string& path) {
  auto v = VerifySession(path);
  HAIR_FUZZ_CHECK(v.ok(), "the written session cannot be verified: " + v.status().ToString());
  HAIR_FUZZ_CHECK(v->ok(), "the written session does not verify: " + v->BriefReport());
  auto m = ReadManifest(path);
  HAIR_FUZZ_CHECK(m.ok(), m.status().ToString());
  for (const auto& s : m->stations) {
    if (s.present) continue;
    HAIR_FUZZ_CHECK(!s.missing_reason.empty(), "a missing station without its reason");
    const fs::path folder = fs::path(path) / StationFolder(s.station_id);
    HAIR_FUZZ_CHECK(!fs::exists(folder) || fs::is_empty(folder),
                    "station " + std::to_string(s.station_id) + " is missing (" + s.missing_reason + ") but left files in " + folder.string());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] {
    google::protobuf::SetLogHandler(nullptr);
    spdlog::set_level(spdlog::level::off);
    return true;
  }();
  (void)quiet;
  if (size < 1) return 0;
  const Mode mode = Mode(data[0] % 4);
  const std::vector<std::string> frames = fuzz::SplitFrames(data + 1, size - 1, 9);
  if (frames.empty()) return 0;
  std::vector<std::string_view> blobs(frames.begin() + 1, frames.end());

  Server server(fuzz::ScratchDir() / "server");
  zmq::socket_t station = Dealer(server.stations());
  zmq::socket_t op = Dealer(server.operators());
  if (mode != kNewStation) {
    HAIR_FUZZ_CHECK(net::Send(station, "", net::Message{1, 0, StationHello()}).ok(), "hello not sent");
    auto welcome = Next(station, op, 5000);
    HAIR_FUZZ_CHECK(welcome && welcome->first == 0 && std::holds_alternative<net::Welcome>(welcome->second.message.payload), "station 1 was not welcomed");
  }

  // The input.
  std::string capture_id;
  bool answered_capture = false;
  if (mode == kCaptureAnswer) {
    HAIR_FUZZ_CHECK(net::Send(op, "", net::Message{kCaptureRequestId, 0, net::CaptureRequest{"fuzz", net::CaptureKind::kHair, 1, true}}).ok(),
                    "capture request not sent");
    auto command = Next(station, op, 5000);
    HAIR_FUZZ_CHECK(command && command->first == 0 && std::holds_alternative<net::CaptureCommand>(command->second.message.payload),
                    "station 1 got no capture command");
    capture_id = std::get<net::CaptureCommand>(command->second.message.payload).capture_id;
    const std::string envelope = AsAnswerTo(frames[0], capture_id, &answered_capture);
    HAIR_FUZZ_CHECK(net::SendSerialized(station, "", envelope, blobs).ok(), "input not sent");
  } else {
    zmq::socket_t& from = mode == kOperator ? op : station;
    HAIR_FUZZ_CHECK(net::SendSerialized(from, "", frames[0], blobs).ok(), "input not sent");
  }

  // The probes, behind the input on each socket.
  HAIR_FUZZ_CHECK(net::Send(station, "", net::Message{kProbeId, 0, net::ClockPing{1, 1, 1}}).ok(), "ping not sent");
  HAIR_FUZZ_CHECK(net::Send(op, "", net::Message{kProbeId, 0, net::ListStationsRequest{}}).ok(), "station list request not sent");
  bool pong = false, listed = false, capture_done = mode != kCaptureAnswer;
  std::string seen;
  const int64_t give_up = MonotonicNs() + 5'000'000'000;
  while (!(pong && listed && capture_done) && MonotonicNs() < give_up) {
    auto next = Next(station, op, 20);
    if (!next) continue;
    const net::Message& m = next->second.message;
    if (next->first == 0) {
      seen += std::string(" station:") + net::PayloadName(m.payload);
      if (auto* c = std::get_if<net::CaptureCommand>(&m.payload))
        HAIR_FUZZ_CHECK(net::Send(station, "", net::Message{2, m.message_id, Failed(c->capture_id)}).ok(), "answer not sent");
      if (m.reply_to == kProbeId && !pong) {
        pong = true;
        // Behind the input and the probe: a capture the input did not answer is answered now.
        if (mode == kCaptureAnswer && !answered_capture)
          HAIR_FUZZ_CHECK(net::Send(station, "", net::Message{3, 0, Failed(capture_id)}).ok(), "answer not sent");
      }
      continue;
    }
    seen += std::string(" operator:") + net::PayloadName(m.payload);
    if (m.reply_to == kProbeId) listed = listed || std::holds_alternative<net::ListStationsReply>(m.payload);
    if (mode == kCaptureAnswer && m.reply_to == kCaptureRequestId) {
      if (auto* reply = std::get_if<net::CaptureReply>(&m.payload)) {
        HAIR_FUZZ_CHECK(reply->capture_id == capture_id, "the capture reply names another capture");
        CheckSession(reply->session_path);
      } else {
        HAIR_FUZZ_CHECK(std::holds_alternative<net::ErrorReply>(m.payload), std::string("the capture request was answered with ") + net::PayloadName(m.payload));
      }
      capture_done = true;
    }
  }
  HAIR_FUZZ_CHECK(pong, "the server did not answer station 1's clock ping within 5 s after the input; it sent:" + seen);
  HAIR_FUZZ_CHECK(listed, "the server did not answer the operator's station list within 5 s after the input; it sent:" + seen);
  HAIR_FUZZ_CHECK(capture_done, "the capture was not answered within 5 s after the input; the server sent:" + seen);
  server.Stop(op);
  return 0;
}
