#include "server/service/capture_coordinator.h"

#include "common/core/clock.h"
#include "common/io/session_store.h"

namespace hair::service {

Status CaptureOptions::Validate() const {
  if (capture_timeout_ms < 500) return InvalidArgument("capture_timeout_ms must be at least 500");
  if (trigger_margin_ms < 10 || trigger_margin_ms > 10000) return InvalidArgument("trigger_margin_ms must be 10..10000");
  if (default_depth_frames < 1 || default_depth_frames > 64) return InvalidArgument("default_depth_frames must be 1..64");
  return Status::Ok();
}

bool PendingCapture::Answered() const {
  for (const auto& [id, command] : commands)
    if (!results.count(id) && !missing.count(id)) return false;
  return true;
}

CaptureCoordinator::CaptureCoordinator(const CaptureOptions& options) : options_(options) {}

Result<StartedCapture> CaptureCoordinator::Start(const net::CaptureRequest& request, const StationRegistry& registry,
                                                 const std::string& operator_peer, uint64_t operator_message, int64_t now_ns, int64_t wall_ns) {
  if (request.label.empty()) return InvalidArgument("capture needs a --label");
  auto name = SessionFolderName(wall_ns, request.label);
  if (!name.ok()) return name.status();
  const std::vector<int> live = registry.Live();
  if (live.empty()) return FailedPrecondition("no station is connected; start hair-node on the station PCs");
  PendingCapture c;
  c.id = "cap-" + UtcCompact(wall_ns) + "-" + std::to_string(++counter_);
  c.request = request;
  if (c.request.depth_frames == 0) c.request.depth_frames = options_.default_depth_frames;
  c.trigger_ns = now_ns + int64_t(options_.trigger_margin_ms) * 1'000'000;
  c.deadline_ns = c.trigger_ns + int64_t(options_.capture_timeout_ms) * 1'000'000;
  c.wall_ns = wall_ns;
  c.operator_peer = operator_peer;
  c.operator_message = operator_message;
  // A station that registered and was then lost is still part of the rig: without it the
  // session is partial, and the manifest says why.
  const std::vector<int> expected = options_.expected_stations.empty() ? registry.Registered() : options_.expected_stations;
  for (int id : expected)
    if (std::string why = registry.AbsenceReason(id); !why.empty()) c.missing[id] = why;
  StartedCapture started;
  started.capture_id = c.id;
  for (int id : live) {
    StationCommand sc;
    sc.station_id = id;
    sc.peer = registry.Find(id)->peer;
    sc.command.capture_id = c.id;
    sc.command.kind = request.kind == net::CaptureKind::kUnspecified ? net::CaptureKind::kHair : request.kind;
    sc.command.trigger_server_ns = c.trigger_ns;
    sc.command.depth_frames = c.request.depth_frames;
    sc.command.dslr = request.dslr;
    sc.command.label = request.label;
    c.commands[id] = sc.command;
    started.commands.push_back(std::move(sc));
  }
  captures_[c.id] = std::move(c);
  return started;
}

std::vector<StationCommand> CaptureCoordinator::Unanswered(int station_id, const std::string& peer) const {
  std::vector<StationCommand> out;
  for (const auto& [id, c] : captures_) {
    const auto command = c.commands.find(station_id);
    if (command == c.commands.end() || c.results.count(station_id) || c.missing.count(station_id)) continue;
    out.push_back({station_id, peer, command->second});
  }
  return out;
}

Status CaptureCoordinator::AddResult(int station_id, const net::CaptureResult& result, std::vector<std::string> blobs, uint64_t envelope_bytes) {
  auto it = captures_.find(result.capture_id);
  if (it == captures_.end())
    return NotFound("station " + std::to_string(station_id) + " sent a result for unknown or finished capture '" + result.capture_id + "'");
  PendingCapture& c = it->second;
  if (result.blobs.size() != blobs.size()) {
    c.missing[station_id] = "its result announced " + std::to_string(result.blobs.size()) + " blobs and carried " + std::to_string(blobs.size());
    return Status::Ok();
  }
  if (!result.ok) {
    c.missing[station_id] = "the station failed: " + result.error;
    return Status::Ok();
  }
  StationResult sr;
  sr.result = result;
  sr.wire_bytes = envelope_bytes;
  for (const auto& b : blobs) sr.wire_bytes += b.size();
  sr.blobs = std::move(blobs);
  c.results[station_id] = std::move(sr);
  return Status::Ok();
}

std::vector<PendingCapture> CaptureCoordinator::TakeDue(int64_t now_ns) {
  std::vector<PendingCapture> due;
  for (auto it = captures_.begin(); it != captures_.end();) {
    PendingCapture& c = it->second;
    if (!c.Answered() && now_ns <= c.deadline_ns) {
      ++it;
      continue;
    }
    for (const auto& [id, command] : c.commands)
      if (!c.results.count(id) && !c.missing.count(id)) c.missing[id] = "no result within " + std::to_string(options_.capture_timeout_ms) + " ms";
    due.push_back(std::move(c));
    it = captures_.erase(it);
  }
  return due;
}

}  // namespace hair::service
