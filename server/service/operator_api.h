// The operator API of hair-server (DESIGN §1, §4): one handler per request hairctl sends, each
// returning the plain reply. A capture is answered later, when it is due (capture_server.cc);
// its handler gives the commands for the stations instead.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/net/messages.h"
#include "server/service/capture_coordinator.h"
#include "server/service/job_runner.h"
#include "server/service/station_registry.h"

namespace hair::service {

// What one request comes to: a reply now (none for a capture that started), and commands to
// send to stations.
struct OperatorOutcome {
  std::optional<net::Payload> reply;
  std::vector<StationCommand> commands;
};

// The sessions in a store, by name. An empty store is still an answer.
net::ListSessionsReply ListStoredSessions(const std::filesystem::path& session_root);

class OperatorApi {
 public:
  OperatorApi(std::filesystem::path session_root, const StationRegistry& registry, CaptureCoordinator& captures, JobRunner& jobs);

  // Dispatches a request from peer to its handler. now_ns is the server's monotonic clock,
  // wall_ns UTC (names sessions and rigs).
  OperatorOutcome Handle(const std::string& peer, const net::Message& request, int64_t now_ns, int64_t wall_ns);

  net::ListStationsReply OnListStations(int64_t now_ns) const;
  net::ListSessionsReply OnListSessions() const;
  OperatorOutcome OnCapture(const std::string& peer, uint64_t message_id, const net::CaptureRequest& request, int64_t now_ns, int64_t wall_ns);
  net::Payload OnCalibrate(const net::CalibrateRequest& request, int64_t wall_ns);
  net::Payload OnReconstruct(const net::ReconstructRequest& request);
  net::Payload OnJobStatus(const net::JobStatusRequest& request) const;
  net::ListJobsReply OnListJobs() const;
  net::Payload OnCancelJob(const net::CancelJobRequest& request);
  // Anything else: what this server serves.
  net::ErrorReply OnUnsupported(const net::Payload& request) const;

 private:
  std::filesystem::path session_root_;
  const StationRegistry& registry_;
  CaptureCoordinator& captures_;
  JobRunner& jobs_;
};

}  // namespace hair::service
