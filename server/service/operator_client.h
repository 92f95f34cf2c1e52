// hairctl's client of a hair-server's operator endpoint (DESIGN §1, §4): one request, one reply
// within a timeout, or an error that says what to check; and the reply handling hairctl prints
// from: what changed between two looks at the rig (watch), and which job progress is worth a line.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/messages.h"

namespace hair::service {

struct OperatorClientOptions {
  // The server's operator endpoint.
  std::string endpoint = "tcp://127.0.0.1:5771";
  // This operator's CURVE key pair (.key) and the server's public key (.pub).
  std::string key_file;
  std::string server_key_file;
  // Plaintext, for a closed test bench.
  bool insecure = false;
  // How long to wait for a reply, ms (1 or more).
  int timeout_ms = 3000;
  // How much longer a capture waits: the server answers when every station has answered or timed out, ms.
  int capture_extra_ms = 60000;
  Status Validate() const;
};

// How a request reaches a server and its reply comes back within timeout_ms: hair-server's own
// front ends (the web console) hand it to the server's operator API in-process
// (CaptureServer::AskLocal). An error is a transport failure; the reply may be an ErrorReply.
using OperatorTransport = std::function<Result<net::Payload>(net::Payload request, int timeout_ms)>;

class OperatorClient {
 public:
  // transport empty: a ZeroMQ DEALER socket (CURVE unless insecure) to options.endpoint.
  explicit OperatorClient(OperatorClientOptions options, OperatorTransport transport = {});

  // One request on a fresh socket, and its reply within timeout_ms. No reply, a malformed one,
  // an ErrorReply ("the server says: ...", with the reply's code) or a Reject ("the server
  // refused: ...", kFailedPrecondition) is an error whose message is the line to show the operator.
  Result<net::Payload> Ask(net::Payload request, int timeout_ms) const;

  Result<net::ListStationsReply> ListStations() const;
  Result<net::ListSessionsReply> ListSessions() const;
  Result<net::CaptureReply> Capture(const net::CaptureRequest& request) const;
  Result<net::JobStarted> Calibrate(const net::CalibrateRequest& request) const;
  Result<net::JobStarted> Reconstruct(const net::ReconstructRequest& request) const;
  Result<net::ListJobsReply> ListJobs() const;
  Result<net::JobProgress> JobStatus(const std::string& job_id) const;
  Result<net::JobProgress> CancelJob(const std::string& job_id) const;
  const OperatorClientOptions& options() const { return options_; }

 private:
  Result<net::Payload> AskSocket(net::Payload request, int timeout_ms) const;
  OperatorClientOptions options_;
  OperatorTransport transport_;
};

// One look at the rig: its stations, its sessions and the server's jobs.
struct RigLook {
  net::ListStationsReply stations;
  net::ListSessionsReply sessions;
  net::ListJobsReply jobs;
};
Result<RigLook> LookAtRig(const OperatorClient& client);

// One change hairctl watch reports: its name ("station", "session", "job", "watching",
// "server_unreachable", "server_back") and its fields, fields["text"] being the line a person reads.
struct WatchEvent {
  std::string name;
  nlohmann::json fields;
};

// What changed between looks: stations joining, changing state, leaving; new sessions (those
// there at the first look are not news); jobs queued, moving to a new stage or a tenth further,
// and ending (jobs finished before the first look are not news); the server going away and
// coming back.
class RigWatch {
 public:
  explicit RigWatch(std::string endpoint);
  std::vector<WatchEvent> Update(const Result<RigLook>& look);

 private:
  void StationEvents(const net::ListStationsReply& stations, std::vector<WatchEvent>& events);
  void SessionEvents(const net::ListSessionsReply& sessions, std::vector<WatchEvent>& events);
  void JobEvents(const net::ListJobsReply& jobs, std::vector<WatchEvent>& events);
  std::string endpoint_;
  std::map<std::string, net::JobProgress> jobs_;  // job id -> its last progress shown
  std::map<int, std::string> state_;              // station -> state name
  std::set<std::string> sessions_;                // paths
  bool first_ = true, reachable_ = true;
};

// Which progress of a job a person sees: a line per stage, not per image (image counts change
// fast), and one when the fraction moved by a tenth, and always the last one. Not following (one look),
// every progress is shown.
class JobProgressLines {
 public:
  explicit JobProgressLines(bool follow) : follow_(follow) {}
  bool Shows(const net::JobProgress& progress);

 private:
  bool follow_;
  std::string last_stage_;
  double last_fraction_ = -1;
};

// Asks for a job's progress (or cancels it), and when following asks again every poll_ms until
// it has finished, calling on_progress for every answer. Returns the last answer.
Result<net::JobProgress> FollowJob(const OperatorClient& client, const std::string& job_id, bool cancel, bool follow,
                                   const std::function<void(const net::JobProgress&)>& on_progress, int poll_ms = 300,
                                   const std::function<bool()>& stop = {});

}  // namespace hair::service
