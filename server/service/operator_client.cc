#include "server/service/operator_client.h"

#include <chrono>
#include <cstdio>
#include <thread>
#include <zmq.hpp>

#include "common/net/curve.h"
#include "common/net/wire.h"

namespace hair::service {
namespace {

template <typename T>
Result<T> As(Result<net::Payload> reply, const char* asked) {
  if (!reply.ok()) return reply.status();
  if (auto* r = std::get_if<T>(&*reply)) return std::move(*r);
  return DataLoss(std::string("bad reply from the server: '") + net::PayloadName(*reply) + "' to a '" + asked + "' request");
}

}  // namespace

Status OperatorClientOptions::Validate() const {
  if (endpoint.empty()) return InvalidArgument("no server endpoint: give --server tcp://HOST:PORT");
  if (timeout_ms < 1) return InvalidArgument("timeout_ms must be 1 or more");
  if (capture_extra_ms < 0) return InvalidArgument("capture_extra_ms must be 0 or more");
  return Status::Ok();
}

OperatorClient::OperatorClient(OperatorClientOptions options, OperatorTransport transport)
    : options_(std::move(options)), transport_(std::move(transport)) {}

Result<net::Payload> OperatorClient::Ask(net::Payload request, int timeout_ms) const {
  HAIR_ASSIGN_OR_RETURN(net::Payload reply, transport_ ? transport_(std::move(request), timeout_ms) : AskSocket(std::move(request), timeout_ms));
  if (auto* e = std::get_if<net::ErrorReply>(&reply)) return Status(e->code, "the server says: " + e->message);
  if (auto* e = std::get_if<net::Reject>(&reply)) return FailedPrecondition("the server refused: " + e->message);
  return reply;
}

Result<net::Payload> OperatorClient::AskSocket(net::Payload request, int timeout_ms) const {
  const auto& o = options_;
  zmq::context_t ctx(1);
  zmq::socket_t sock(ctx, zmq::socket_type::dealer);
  sock.set(zmq::sockopt::linger, 0);
  if (!o.insecure) {
    if (o.key_file.empty() || o.server_key_file.empty())
      return InvalidArgument("no keys: give --key OPERATOR.key and --server-key SERVER.pub (or set HAIR_KEY and HAIR_SERVER_KEY), or --insecure");
    auto mine = net::ReadCurveKeyFile(o.key_file);
    if (!mine.ok()) return Status(mine.status().code(), mine.status().ToString());
    auto server = net::ReadCurveKeyFile(o.server_key_file);
    if (!server.ok()) return Status(server.status().code(), server.status().ToString());
    net::MakeCurveClient(sock, *mine, server->public_z85);
  }
  try {
    sock.connect(o.endpoint);
  } catch (const zmq::error_t& e) {
    return InvalidArgument("cannot connect to " + o.endpoint + ": " + e.what());
  }
  if (Status s = net::Send(sock, "", net::Message{1, 0, std::move(request)}); !s.ok()) return Status(s.code(), s.ToString());
  zmq::pollitem_t items[] = {{sock.handle(), 0, ZMQ_POLLIN, 0}};
  net::PollOrInterrupted(items, 1, std::chrono::milliseconds(timeout_ms));
  if (!(items[0].revents & ZMQ_POLLIN))
    return Status(StatusCode::kUnavailable, "no reply from " + o.endpoint + " within " + std::to_string(timeout_ms / 1000.0).substr(0, 4) +
                                                " s; is hair-server running there, and is this operator's key in its authorized_keys/operators?");
  auto r = net::Receive(sock, false, {});
  if (auto* err = std::get_if<net::WireError>(&r)) return DataLoss("bad reply from the server: " + err->status.ToString());
  return std::move(std::get<net::WireMessage>(r).message.payload);
}

Result<net::ListStationsReply> OperatorClient::ListStations() const {
  return As<net::ListStationsReply>(Ask(net::ListStationsRequest{}, options_.timeout_ms), "list_stations");
}
Result<net::ListSessionsReply> OperatorClient::ListSessions() const {
  return As<net::ListSessionsReply>(Ask(net::ListSessionsRequest{}, options_.timeout_ms), "list_sessions");
}
Result<net::CaptureReply> OperatorClient::Capture(const net::CaptureRequest& request) const {
  return As<net::CaptureReply>(Ask(request, options_.timeout_ms + options_.capture_extra_ms), "capture");
}
Result<net::JobStarted> OperatorClient::Calibrate(const net::CalibrateRequest& request) const {
  return As<net::JobStarted>(Ask(request, options_.timeout_ms), "calibrate");
}
Result<net::JobStarted> OperatorClient::Reconstruct(const net::ReconstructRequest& request) const {
  return As<net::JobStarted>(Ask(request, options_.timeout_ms), "reconstruct");
}
Result<net::ListJobsReply> OperatorClient::ListJobs() const {
  return As<net::ListJobsReply>(Ask(net::ListJobsRequest{}, options_.timeout_ms), "list_jobs");
}
Result<net::JobProgress> OperatorClient::JobStatus(const std::string& job_id) const {
  return As<net::JobProgress>(Ask(net::JobStatusRequest{job_id}, options_.timeout_ms), "job_status");
}
Result<net::JobProgress> OperatorClient::CancelJob(const std::string& job_id) const {
  return As<net::JobProgress>(Ask(net::CancelJobRequest{job_id}, options_.timeout_ms), "cancel_job");
}

Result<RigLook> LookAtRig(const OperatorClient& client) {
  RigLook look;
  HAIR_ASSIGN_OR_RETURN(look.stations, client.ListStations());
  HAIR_ASSIGN_OR_RETURN(look.sessions, client.ListSessions());
  HAIR_ASSIGN_OR_RETURN(look.jobs, client.ListJobs());
  return look;
}

RigWatch::RigWatch(std::string endpoint) : endpoint_(std::move(endpoint)) {}

std::vector<WatchEvent> RigWatch::Update(const Result<RigLook>& look) {
  std::vector<WatchEvent> events;
  if (!look.ok()) {
    const std::string why = look.status().message();
    if (reachable_) events.push_back({"server_unreachable", {{"text", "server unreachable: " + why}, {"error", why}}});
    reachable_ = false;
    return events;
  }
  if (!reachable_) events.push_back({"server_back", {{"text", "server answers again at " + endpoint_}}});
  reachable_ = true;
  StationEvents(look->stations, events);
  SessionEvents(look->sessions, events);
  JobEvents(look->jobs, events);
  if (first_)
    events.push_back({"watching",
                      {{"text", "watching " + endpoint_ + ": " + std::to_string(state_.size()) + " stations, " + std::to_string(sessions_.size()) +
                                    " sessions, " + std::to_string(jobs_.size()) + " jobs"},
                       {"stations", state_.size()},
                       {"sessions", sessions_.size()},
                       {"jobs", jobs_.size()}}});
  first_ = false;
  return events;
}

void RigWatch::StationEvents(const net::ListStationsReply& stations, std::vector<WatchEvent>& events) {
  std::set<int> seen;
  for (const auto& s : stations.stations) {
    seen.insert(s.station_id);
    const std::string now = net::StationStateName(s.state);
    auto it = state_.find(s.station_id);
    char text[200];
    if (it == state_.end()) {
      std::snprintf(text, sizeof text, "station %d %s on %s (clock offset %.3f ms)", s.station_id, now.c_str(), s.host.c_str(), s.clock_offset_ms);
      events.push_back({"station", {{"text", text}, {"station", s.station_id}, {"state", now}, {"host", s.host}}});
    } else if (it->second != now) {
      std::snprintf(text, sizeof text, "station %d %s -> %s (last heartbeat %.0f ms ago)", s.station_id, it->second.c_str(), now.c_str(),
                    s.last_heartbeat_age_ms);
      events.push_back({"station", {{"text", text}, {"station", s.station_id}, {"state", now}, {"was", it->second}}});
    }
    state_[s.station_id] = now;
  }
  for (auto it = state_.begin(); it != state_.end();) {
    if (seen.count(it->first)) {
      ++it;
      continue;
    }
    events.push_back(
        {"station", {{"text", "station " + std::to_string(it->first) + " left the registry"}, {"station", it->first}, {"state", "gone"}}});
    it = state_.erase(it);
  }
}

void RigWatch::SessionEvents(const net::ListSessionsReply& sessions, std::vector<WatchEvent>& events) {
  for (const auto& s : sessions.sessions) {
    if (!sessions_.insert(s.path).second || first_) continue;
    const std::string kind = s.kind == net::CaptureKind::kCalibration ? "calibration" : "hair";
    events.push_back({"session",
                      {{"text", "new " + kind + " session " + s.path + (s.partial ? " (PARTIAL)" : "")},
                       {"session", s.path},
                       {"kind", kind},
                       {"partial", s.partial}}});
  }
}

void RigWatch::JobEvents(const net::ListJobsReply& jobs, std::vector<WatchEvent>& events) {
  for (const auto& p : jobs.jobs) {
    auto it = jobs_.find(p.job_id);
    const bool known = it != jobs_.end();
    if (first_ && net::IsFinished(p.state)) {
      jobs_[p.job_id] = p;
      continue;
    }
    if (known) {
      const net::JobProgress& was = it->second;
      const bool news = was.state != p.state || was.stage != p.stage || p.fraction >= was.fraction + 0.1;
      if (!news) continue;
    }
    char pct[16];
    std::snprintf(pct, sizeof pct, "%3.0f%%", 100 * p.fraction);
    std::string text = "job " + p.job_id + " " + net::JobStateName(p.state) + " " + pct + " " + p.stage;
    if (p.state == net::JobState::kRunning && !p.message.empty()) text += ": " + p.message.substr(0, p.message.find('\n'));
    if (p.state == net::JobState::kFailed || p.state == net::JobState::kCancelled) text += ": " + p.message.substr(0, p.message.find('\n'));
    if (p.state == net::JobState::kSucceeded) text += ": " + p.result_path;
    events.push_back({"job",
                      {{"text", text},
                       {"job_id", p.job_id},
                       {"state", net::JobStateName(p.state)},
                       {"stage", p.stage},
                       {"fraction", p.fraction},
                       {"message", p.message},
                       {"result", p.result_path}}});
    jobs_[p.job_id] = p;
  }
}

bool JobProgressLines::Shows(const net::JobProgress& p) {
  const bool done = net::IsFinished(p.state);
  if (p.stage == last_stage_ && !done && follow_ && p.fraction < last_fraction_ + 0.1) return false;
  const std::string kind = p.stage.substr(0, p.stage.find(" ("));
  const bool shows = kind != last_stage_.substr(0, last_stage_.find(" (")) || p.fraction >= last_fraction_ + 0.1 || done || !follow_;
  if (shows) last_fraction_ = p.fraction;
  last_stage_ = p.stage;
  return shows;
}

Result<net::JobProgress> FollowJob(const OperatorClient& client, const std::string& job_id, bool cancel, bool follow,
                                   const std::function<void(const net::JobProgress&)>& on_progress, int poll_ms, const std::function<bool()>& stop) {
  for (;;) {
    HAIR_ASSIGN_OR_RETURN(net::JobProgress p, cancel ? client.CancelJob(job_id) : client.JobStatus(job_id));
    if (on_progress) on_progress(p);
    if (net::IsFinished(p.state) || !follow || (stop && stop())) return p;
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

}  // namespace hair::service
