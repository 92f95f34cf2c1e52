#include "server/service/capture_server.h"

#include <spdlog/spdlog.h>

#include <map>
#include <set>

#include "common/core/clock.h"
#include "common/io/session_store.h"
#include "common/net/curve.h"
#include "server/service/capture_session.h"
#include "server/service/local_operator.h"
#include "server/service/operator_api.h"

namespace hair::service {

Status CaptureServerOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(registry().Validate());
  HAIR_RETURN_IF_ERROR(capture().Validate());
  HAIR_RETURN_IF_ERROR(jobs().Validate());
  if (!insecure && keys_dir.empty())
    return InvalidArgument(
        "no keys: give a keys folder (server.key, authorized_keys/stations, authorized_keys/operators; hair-keys rig makes one) "
        "or run --insecure on a closed test bench");
  return Status::Ok();
}

StationRegistryOptions CaptureServerOptions::registry() const { return {.heartbeat_timeout_ms = heartbeat_timeout_ms}; }

CaptureOptions CaptureServerOptions::capture() const {
  CaptureOptions c;
  c.session_root = session_root;
  c.capture_timeout_ms = capture_timeout_ms;
  c.trigger_margin_ms = trigger_margin_ms;
  c.expected_stations = expected_stations;
  return c;
}

JobRunnerOptions CaptureServerOptions::jobs() const {
  JobRunnerOptions j;
  j.session_root = session_root;
  j.calibration_root = calibration_root;
  j.reconstruction_root = reconstruction_root;
  j.annotation_root = annotation_root;
  j.reconstruct_executable = reconstruct_executable;
  j.reconstruct_args = reconstruct_args;
  j.cancel_grace_s = cancel_grace_s;
  return j;
}

// One thread: owns both ROUTER sockets and the ZAP socket, and every part of the service.
class CaptureServer::Actor {
 public:
  Actor(CaptureServerOptions o, CalibrateRigFn calibrate)
      : o_(std::move(o)),
        registry_(o_.registry()),
        captures_(o_.capture()),
        jobs_(o_.jobs(), std::move(calibrate)),
        api_(o_.session_root, registry_, captures_, jobs_) {}

  Status Bind();
  std::string Endpoint(bool stations) const { return (stations ? stations_ : operators_).get(zmq::sockopt::last_endpoint); }
  void Run(const std::atomic<bool>& stop);

 private:
  void Send(zmq::socket_t& s, const std::string& peer, uint64_t reply_to, net::Payload payload) {
    net::Message m{next_id_++, reply_to, std::move(payload)};
    if (Status st = net::Send(s, peer, m); !st.ok()) spdlog::warn("reply failed: {}", st.ToString());
  }
  // Answers an operator: over the operator socket, or to a front end inside this process.
  void ReplyToOperator(const std::string& peer, uint64_t reply_to, net::Payload payload) {
    if (LocalOperatorQueue::IsLocalPeer(peer)) return local_.Answer(peer, std::move(payload));
    Send(operators_, peer, reply_to, std::move(payload));
  }
  void Reject(zmq::socket_t& s, const std::string& peer, uint64_t reply_to, net::RejectReason reason, const std::string& why) {
    Send(s, peer, reply_to, net::Reject{reason, why});
  }

  void OnStationMessage(net::WireMessage& m);
  void OnHello(const net::WireMessage& m, const net::Hello& hello, int64_t now_ns);
  void OnHeartbeat(const RegisteredStation& s, const net::Heartbeat& beat);
  void OnClockPing(const net::WireMessage& m, const net::ClockPing& ping, int64_t now_ns);
  void OnCaptureResult(const RegisteredStation& s, net::WireMessage& m, const net::CaptureResult& result);
  void OnPreview(const RegisteredStation& s, const net::WireMessage& m, const net::Preview& preview, int64_t now_ns);
  void OnOperatorRequest(const std::string& peer, const net::Message& m);
  void ServeLocalOperators();
  void FinishCapture(const PendingCapture& c);
  void Tick();

  CaptureServerOptions o_;
  zmq::context_t ctx_{1};
  zmq::socket_t stations_{ctx_, zmq::socket_type::router};
  zmq::socket_t operators_{ctx_, zmq::socket_type::router};
  std::unique_ptr<net::ZapHandler> zap_;
  uint64_t next_id_ = 1;
  StationRegistry registry_;
  CaptureCoordinator captures_;
  JobRunner jobs_;
  OperatorApi api_;

 public:
  LocalOperatorQueue local_;
  PreviewStore previews_;
};

Status CaptureServer::Actor::Bind() {
  HAIR_RETURN_IF_ERROR(o_.Validate());
  // A server killed while writing a session leaves its temporary folder; nothing can finish it.
  HAIR_ASSIGN_OR_RETURN(std::vector<std::string> unfinished, RemoveUnfinishedSessionWrites(o_.session_root));
  for (const auto& name : unfinished)
    spdlog::warn("removed the unfinished write of session {} in {}: the server stopped before it was complete", name, o_.session_root.string());
  try {
    for (zmq::socket_t* s : {&stations_, &operators_}) {
      s->set(zmq::sockopt::linger, 0);
      s->set(zmq::sockopt::router_mandatory, false);
      // A frame larger than a whole message may be is never read into memory: ZeroMQ drops the
      // peer when the frame's header announces it. Frames under it are counted and dropped by
      // net::Receive against o_.limits, before anything is parsed.
      s->set(zmq::sockopt::maxmsgsize, int64_t(o_.limits.max_message_bytes));
    }
    if (!o_.insecure) {
      HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair server, net::ReadCurveKeyFile(o_.keys_dir / "server.key"));
      HAIR_ASSIGN_OR_RETURN(std::set<std::string> station_keys, net::ReadAuthorizedKeys(o_.keys_dir / "authorized_keys" / "stations"));
      HAIR_ASSIGN_OR_RETURN(std::set<std::string> operator_keys, net::ReadAuthorizedKeys(o_.keys_dir / "authorized_keys" / "operators"));
      zap_ = std::make_unique<net::ZapHandler>(
          ctx_, std::map<std::string, std::set<std::string>>{{"stations", station_keys}, {"operators", operator_keys}});
      net::MakeCurveServer(stations_, server, "stations");
      net::MakeCurveServer(operators_, server, "operators");
      spdlog::info("CURVE on: {} station keys, {} operator keys admitted", station_keys.size(), operator_keys.size());
    } else {
      spdlog::warn("--insecure: plaintext sockets, any peer is accepted");
    }
    stations_.bind(o_.station_endpoint);
    operators_.bind(o_.operator_endpoint);
  } catch (const zmq::error_t& e) {
    return Status(StatusCode::kUnavailable, std::string("cannot bind ") + o_.station_endpoint + " / " + o_.operator_endpoint + ": " + e.what());
  }
  return Status::Ok();
}

void CaptureServer::Actor::OnStationMessage(net::WireMessage& m) {
  const int64_t now = MonotonicNs();
  const net::Payload& p = m.message.payload;
  if (auto* hello = std::get_if<net::Hello>(&p)) return OnHello(m, *hello, now);
  bool came_back = false;
  const RegisteredStation* s = registry_.Touch(m.peer, now, &came_back);
  if (!s) return Reject(stations_, m.peer, m.message.message_id, net::RejectReason::kUnspecified, "unknown station: say Hello first");
  if (came_back) spdlog::info("station {} is back", s->id);
  if (auto* beat = std::get_if<net::Heartbeat>(&p)) return OnHeartbeat(*s, *beat);
  if (auto* ping = std::get_if<net::ClockPing>(&p)) return OnClockPing(m, *ping, now);
  if (auto* result = std::get_if<net::CaptureResult>(&p)) return OnCaptureResult(*s, m, *result);
  if (auto* preview = std::get_if<net::Preview>(&p)) return OnPreview(*s, m, *preview, now);
  spdlog::warn("station {} sent an unexpected message; ignored", s->id);
}

void CaptureServer::Actor::OnHello(const net::WireMessage& m, const net::Hello& hello, int64_t now_ns) {
  const RegisteredStation* before = registry_.Find(hello.station_id);
  const std::string live_host = before ? before->hello.hostname : "", old_peer = before ? before->peer : "";
  Admission a = registry_.Admit(m.peer, hello, now_ns);
  if (!a.admitted) {
    if (a.reject.reason == net::RejectReason::kDuplicateStation)
      spdlog::warn("refused a second station {} from {} (station {} is live at {})", hello.station_id, hello.hostname, hello.station_id, live_host);
    return Reject(stations_, m.peer, m.message.message_id, a.reject.reason, a.reject.message);
  }
  if (a.handed_over)
    spdlog::info("station {} reconnected from {}: its node's new connection replaces the old one", hello.station_id, hello.hostname);
  else
    spdlog::info("station {} {} from {} ({} devices)", hello.station_id, a.resumed ? "resumed" : "registered", hello.hostname, hello.devices.size());
  Send(stations_, m.peer, m.message.message_id, net::Welcome{hello.station_id, HAIR_VERSION, 1000});
  // A trigger sent to the old connection after the link broke never arrived: the captures still
  // waiting for this station go again on the new one (the node runs each capture id once).
  if (before != nullptr && old_peer != m.peer)
    for (StationCommand& c : captures_.Unanswered(hello.station_id, m.peer)) {
      spdlog::info("station {}: capture {} sent again on its new connection", c.station_id, c.command.capture_id);
      Send(stations_, c.peer, 0, std::move(c.command));
    }
}

void CaptureServer::Actor::OnHeartbeat(const RegisteredStation& s, const net::Heartbeat& beat) {
  registry_.RecordHeartbeat(s.id, beat);
  for (const auto& u : beat.usb_events) spdlog::info("station {}: USB {} {}", s.id, u.attached ? "attached" : "detached", u.description);
}

void CaptureServer::Actor::OnClockPing(const net::WireMessage& m, const net::ClockPing& ping, int64_t now_ns) {
  Send(stations_, m.peer, m.message.message_id, net::ClockPong{ping.sequence, ping.t1_node_ns, now_ns, MonotonicNs()});
}

void CaptureServer::Actor::OnCaptureResult(const RegisteredStation& s, net::WireMessage& m, const net::CaptureResult& result) {
  std::vector<std::string> blobs;
  for (const auto& b : m.blobs) blobs.emplace_back(static_cast<const char*>(b.data()), b.size());
  if (Status st = captures_.AddResult(s.id, result, std::move(blobs), m.envelope_bytes); !st.ok()) spdlog::warn("{}", st.message());
}

void CaptureServer::Actor::OnPreview(const RegisteredStation& s, const net::WireMessage& m, const net::Preview& preview, int64_t now_ns) {
  if (m.blobs.size() != 1 || preview.station_id != s.id) return spdlog::debug("station {}: a preview without its one image; ignored", s.id);
  StationPreview p{preview, std::string(static_cast<const char*>(m.blobs[0].data()), m.blobs[0].size())};
  p.info.server_time_ns = now_ns;
  previews_.Put(std::move(p));
}

void CaptureServer::Actor::OnOperatorRequest(const std::string& peer, const net::Message& m) {
  OperatorOutcome out = api_.Handle(peer, m, MonotonicNs(), WallClockNs());
  for (auto& c : out.commands) Send(stations_, c.peer, 0, std::move(c.command));
  if (out.reply) ReplyToOperator(peer, m.message_id, std::move(*out.reply));
}

void CaptureServer::Actor::ServeLocalOperators() {
  for (auto& r : local_.Take()) OnOperatorRequest(r.peer, net::Message{r.message_id, 0, std::move(r.payload)});
}

// Writes the session of a capture that is complete or timed out, and answers the operator.
void CaptureServer::Actor::FinishCapture(const PendingCapture& c) {
  const int64_t finish_start = MonotonicNs();
  auto written = WriteCaptureSession(o_.session_root, c, registry_);
  if (!written.ok()) {
    spdlog::error("capture {}: {}", c.id, written.status().ToString());
    return ReplyToOperator(c.operator_peer, c.operator_message,
                           net::ErrorReply{"capture " + c.id + " could not be saved: " + written.status().ToString(), written.status().code()});
  }
  for (const auto& w : written->warnings) spdlog::warn("{}", w);
  written->reply.trigger_to_disk_s = (MonotonicNs() - c.trigger_ns) * 1e-9;
  spdlog::info("capture {} saved to {}{}: last result {:.3f} s after T, written in {:.3f} s", c.id, written->dir.string(),
               written->reply.partial ? " (partial)" : "", (finish_start - c.trigger_ns) * 1e-9, (MonotonicNs() - finish_start) * 1e-9);
  ReplyToOperator(c.operator_peer, c.operator_message, std::move(written->reply));
}

void CaptureServer::Actor::Tick() {
  const int64_t now = MonotonicNs();
  for (int id : registry_.MarkSilentLost(now)) spdlog::warn("station {} lost: no heartbeat for {} ms", id, o_.heartbeat_timeout_ms);
  for (const PendingCapture& c : captures_.TakeDue(now)) FinishCapture(c);
}

void CaptureServer::Actor::Run(const std::atomic<bool>& stop) {
  while (!stop) {
    zmq::pollitem_t items[] = {{stations_.handle(), 0, ZMQ_POLLIN, 0},
                               {operators_.handle(), 0, ZMQ_POLLIN, 0},
                               {zap_ ? zap_->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0}};
    net::PollOrInterrupted(items, zap_ ? 3 : 2, std::chrono::milliseconds(20));
    if (zap_ && (items[2].revents & ZMQ_POLLIN)) {
      if (std::string refused = zap_->HandleOne(); !refused.empty()) spdlog::warn("{}", refused);
    }
    for (int k = 0; k < 2; ++k) {
      if (!(items[k].revents & ZMQ_POLLIN)) continue;
      zmq::socket_t& sock = k == 0 ? stations_ : operators_;
      auto received = net::Receive(sock, true, o_.limits);
      if (auto* err = std::get_if<net::WireError>(&received)) {
        spdlog::warn("{} message dropped: {}", k == 0 ? "station" : "operator", err->status.ToString());
        if (!err->peer.empty()) Reject(sock, err->peer, 0, err->reason, err->status.message());
        continue;
      }
      auto& m = std::get<net::WireMessage>(received);
      if (k == 0)
        OnStationMessage(m);
      else
        OnOperatorRequest(m.peer, m.message);
    }
    ServeLocalOperators();
    Tick();
  }
}

CaptureServer::CaptureServer(CaptureServerOptions options, CalibrateRigFn calibrate)
    : actor_(std::make_unique<Actor>(std::move(options), std::move(calibrate))) {}
CaptureServer::~CaptureServer() = default;
Status CaptureServer::Bind() { return actor_->Bind(); }
std::string CaptureServer::bound_station_endpoint() const { return actor_->Endpoint(true); }
std::string CaptureServer::bound_operator_endpoint() const { return actor_->Endpoint(false); }
void CaptureServer::Run(const std::atomic<bool>& stop) { actor_->Run(stop); }
const PreviewStore& CaptureServer::previews() const { return actor_->previews_; }
Result<net::Payload> CaptureServer::AskLocal(net::Payload request, int timeout_ms) { return actor_->local_.Ask(std::move(request), timeout_ms); }

}  // namespace hair::service
