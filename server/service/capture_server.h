// hair-server's capture service (DESIGN §1, §4): the actor that owns the station and operator
// ROUTER sockets (and the ZAP handler under CURVE), polls them and hands each message to its
// part: the station registry, the capture coordinator and its session writer, the operator API
// and the job runner.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/wire.h"
#include "server/service/capture_coordinator.h"
#include "server/service/job_runner.h"
#include "server/service/preview_store.h"
#include "server/service/station_registry.h"

namespace hair::service {

struct CaptureServerOptions {
  // ROUTER endpoints for stations and operators.
  std::string station_endpoint = "tcp://*:5770";
  std::string operator_endpoint = "tcp://*:5771";
  // Where sessions are written.
  std::filesystem::path session_root = "sessions";
  // The calibration store: calibrate jobs write <name>.yaml here, never over an existing file.
  std::filesystem::path calibration_root = "calibrations";
  // Reconstruct jobs write <reconstruction_root>/<session>/ and its .log.
  std::filesystem::path reconstruction_root = "reconstructions";
  // The annotation store: reconstruct jobs with annotations read <annotation_root>/<session>.json.
  std::filesystem::path annotation_root = "annotations";
  // The hair-reconstruct reconstruct jobs run; empty: beside this executable, else on PATH.
  std::filesystem::path reconstruct_executable;
  // Arguments reconstruct jobs add to hair-reconstruct's (e.g. --quality preview --no-render).
  std::vector<std::string> reconstruct_args;
  // How long a cancelled reconstruct has between SIGTERM and SIGKILL, s (0.1..600).
  double cancel_grace_s = 5;
  // A station silent for longer than this is marked lost, ms (100 or more).
  int heartbeat_timeout_ms = 3000;
  // How long a capture waits for each station's result, ms (500 or more).
  int capture_timeout_ms = 15000;
  // T = now + margin: time for the command to reach every station, ms (10..10000).
  int trigger_margin_ms = 300;
  // Stations a full capture must have; missing ones make a partial session. Empty: those registered.
  std::vector<int> expected_stations;
  // CURVE: <keys_dir>/server.key, and the public keys admitted in
  // <keys_dir>/authorized_keys/stations/*.pub and <keys_dir>/authorized_keys/operators/*.pub.
  std::filesystem::path keys_dir;
  // Plaintext, for a closed test bench only.
  bool insecure = false;
  net::WireLimits limits;
  Status Validate() const;

  // The options of the parts, taken from these.
  StationRegistryOptions registry() const;
  CaptureOptions capture() const;
  JobRunnerOptions jobs() const;
};

class CaptureServer {
 public:
  // calibrate: the work of calibrate jobs (RigCalibrationWork); empty, calibrate requests are refused.
  explicit CaptureServer(CaptureServerOptions options, CalibrateRigFn calibrate = {});
  ~CaptureServer();
  // Binds both endpoints; endpoints may use port 0 ("tcp://127.0.0.1:*"), see the bound_* calls.
  Status Bind();
  std::string bound_station_endpoint() const;
  std::string bound_operator_endpoint() const;
  // Serves until stop is set.
  void Run(const std::atomic<bool>& stop);
  // Any thread, while Run serves: one operator request handled by the same operator API as the
  // operator socket's (local_operator.h), and its reply within timeout_ms.
  Result<net::Payload> AskLocal(net::Payload request, int timeout_ms);
  // The stations' latest previews; any thread.
  const PreviewStore& previews() const;

 private:
  class Actor;
  std::unique_ptr<Actor> actor_;
};

}  // namespace hair::service
