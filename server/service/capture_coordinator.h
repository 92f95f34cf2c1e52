// Synchronised captures (DESIGN §1, §4): a request becomes one CaptureCommand per live station
// with a common trigger time T; results come in by capture id; a capture is due when every
// station asked has answered or its deadline has passed. No sockets: the server sends the
// commands and hands a due capture to WriteCaptureSession (capture_session.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/messages.h"
#include "server/service/station_registry.h"

namespace hair::service {

struct CaptureOptions {
  // Where sessions are written.
  std::filesystem::path session_root = "sessions";
  // How long a capture waits for each station's result after T, ms (500 or more).
  int capture_timeout_ms = 15000;
  // T = now + margin: time for the command to reach every station, ms (10..10000).
  int trigger_margin_ms = 300;
  // Depth frames averaged when the request asks for 0 (1..64).
  uint32_t default_depth_frames = 8;
  // Stations a full capture must have; missing ones make a partial session. Empty: every station
  // that registered since the server started, lost ones included.
  std::vector<int> expected_stations;
  Status Validate() const;
};

// One station's result as it arrived: the message, its blobs, and its bytes on the wire.
struct StationResult {
  net::CaptureResult result;
  std::vector<std::string> blobs;
  uint64_t wire_bytes = 0;
};

struct PendingCapture {
  std::string id;
  net::CaptureRequest request;  // depth_frames filled in when the operator gave 0
  int64_t trigger_ns = 0;       // T, server monotonic clock
  int64_t deadline_ns = 0;
  int64_t wall_ns = 0;        // when it was asked for, UTC: names the session
  std::string operator_peer;  // who to answer, and to which message
  uint64_t operator_message = 0;
  std::map<int, net::CaptureCommand> commands;  // the stations asked, and the command each was sent
  std::map<int, std::string> missing;  // station -> why it is not in the session
  std::map<int, StationResult> results;
  // Every station asked has a result or a reason.
  bool Answered() const;
};

// A command for one station, to send to its peer.
struct StationCommand {
  int station_id = 0;
  std::string peer;
  net::CaptureCommand command;
};

struct StartedCapture {
  std::string capture_id;
  std::vector<StationCommand> commands;
};

class CaptureCoordinator {
 public:
  explicit CaptureCoordinator(const CaptureOptions& options = {});

  // Starts a capture on every live station of the registry, at T = now + trigger margin.
  // An error (no label, a bad label, no station) is the operator's answer as it stands.
  Result<StartedCapture> Start(const net::CaptureRequest& request, const StationRegistry& registry, const std::string& operator_peer,
                               uint64_t operator_message, int64_t now_ns, int64_t wall_ns);
  // A result a station sent, with the blobs that came with it. A result whose blob count does not
  // match its announcement, or that says the station failed, records why the station is missing.
  // A result for an unknown or finished capture is an error to log.
  Status AddResult(int station_id, const net::CaptureResult& result, std::vector<std::string> blobs, uint64_t envelope_bytes);
  // Captures answered by all, or past their deadline at now_ns (silent stations marked), in
  // capture id order; they leave the coordinator.
  std::vector<PendingCapture> TakeDue(int64_t now_ns);
  // The commands of the pending captures that asked station_id and have neither its result nor a
  // reason it is missing, addressed to `peer`, in capture id order: for a station whose node came
  // back on a new connection, since a command sent while its old one was dying is lost with it.
  std::vector<StationCommand> Unanswered(int station_id, const std::string& peer) const;
  size_t pending() const { return captures_.size(); }
  const CaptureOptions& options() const { return options_; }

 private:
  CaptureOptions options_;
  std::map<std::string, PendingCapture> captures_;
  uint64_t counter_ = 0;
};

}  // namespace hair::service
