#include "server/service/operator_api.h"

#include <spdlog/spdlog.h>

#include "common/io/session_store.h"

namespace hair::service {
namespace {

template <typename T>
net::Payload ReplyOrError(const Result<T>& r) {
  if (!r.ok()) return net::ErrorReply{r.status().message(), r.status().code()};
  return *r;
}

}  // namespace

net::ListSessionsReply ListStoredSessions(const std::filesystem::path& session_root) {
  net::ListSessionsReply r;
  for (const auto& p : ListSessions(session_root)) {
    net::SessionInfo si;
    si.name = p.filename().string();
    si.path = std::filesystem::absolute(p).string();
    if (auto man = ReadManifest(p); man.ok()) {
      si.kind = man->IsCalibration() ? net::CaptureKind::kCalibration : net::CaptureKind::kHair;
      si.partial = man->partial;
      si.created_utc = man->created_utc;
    }
    r.sessions.push_back(std::move(si));
  }
  return r;
}

OperatorApi::OperatorApi(std::filesystem::path session_root, const StationRegistry& registry, CaptureCoordinator& captures, JobRunner& jobs)
    : session_root_(std::move(session_root)), registry_(registry), captures_(captures), jobs_(jobs) {}

OperatorOutcome OperatorApi::Handle(const std::string& peer, const net::Message& m, int64_t now_ns, int64_t wall_ns) {
  const net::Payload& p = m.payload;
  if (std::holds_alternative<net::ListStationsRequest>(p)) return {OnListStations(now_ns), {}};
  if (std::holds_alternative<net::ListSessionsRequest>(p)) return {OnListSessions(), {}};
  if (auto* c = std::get_if<net::CaptureRequest>(&p)) return OnCapture(peer, m.message_id, *c, now_ns, wall_ns);
  if (auto* c = std::get_if<net::CalibrateRequest>(&p)) return {OnCalibrate(*c, wall_ns), {}};
  if (auto* r = std::get_if<net::ReconstructRequest>(&p)) return {OnReconstruct(*r), {}};
  if (auto* j = std::get_if<net::JobStatusRequest>(&p)) return {OnJobStatus(*j), {}};
  if (std::holds_alternative<net::ListJobsRequest>(p)) return {OnListJobs(), {}};
  if (auto* j = std::get_if<net::CancelJobRequest>(&p)) return {OnCancelJob(*j), {}};
  return {OnUnsupported(p), {}};
}

net::ListStationsReply OperatorApi::OnListStations(int64_t now_ns) const { return registry_.Status(now_ns); }

net::ListSessionsReply OperatorApi::OnListSessions() const { return ListStoredSessions(session_root_); }

OperatorOutcome OperatorApi::OnCapture(const std::string& peer, uint64_t message_id, const net::CaptureRequest& request, int64_t now_ns,
                                       int64_t wall_ns) {
  auto started = captures_.Start(request, registry_, peer, message_id, now_ns, wall_ns);
  if (!started.ok()) return {net::ErrorReply{started.status().message(), started.status().code()}, {}};
  const uint32_t frames = started->commands.empty() ? 0 : started->commands.front().command.depth_frames;
  spdlog::info("capture {} '{}': {} stations, T in {} ms, {} frames", started->capture_id, request.label, started->commands.size(),
               captures_.options().trigger_margin_ms, frames);
  return {std::nullopt, std::move(started->commands)};
}

net::Payload OperatorApi::OnCalibrate(const net::CalibrateRequest& request, int64_t wall_ns) {
  return ReplyOrError(jobs_.StartCalibration(request, wall_ns));
}

net::Payload OperatorApi::OnReconstruct(const net::ReconstructRequest& request) { return ReplyOrError(jobs_.StartReconstruction(request)); }

net::ListJobsReply OperatorApi::OnListJobs() const { return jobs_.List(); }

net::Payload OperatorApi::OnJobStatus(const net::JobStatusRequest& request) const { return ReplyOrError(jobs_.Progress(request.job_id)); }

net::Payload OperatorApi::OnCancelJob(const net::CancelJobRequest& request) { return ReplyOrError(jobs_.Cancel(request.job_id)); }

net::ErrorReply OperatorApi::OnUnsupported(const net::Payload& request) const {
  return {std::string("this server build does not run '") + net::PayloadName(request) +
          "' requests yet; it serves list_stations, capture, list_sessions, calibrate, reconstruct, job_status, list_jobs and cancel_job",
          StatusCode::kInvalidArgument};
}

}  // namespace hair::service
