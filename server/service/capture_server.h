// hair-server's capture service: the station registry, the clock-sync replies, synchronised
// captures with a per-station timeout, the session store, the operator API (DESIGN §1, §4), and
// calibrate jobs that run the rig calibration on stored sessions in the background.
#pragma once

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/wire.h"

namespace hair::service {

struct CaptureServerOptions {
  // ROUTER endpoints for stations and operators.
  std::string station_endpoint = "tcp://*:5770";
  std::string operator_endpoint = "tcp://*:5771";
  // Where sessions are written.
  std::filesystem::path session_root = "sessions";
  // The calibration store: calibrate jobs write <name>.yaml here, never over an existing file.
  std::filesystem::path calibration_root = "calibrations";
  // A station silent for longer than this is marked lost, ms.
  int heartbeat_timeout_ms = 3000;
  // How long a capture waits for each station's result, ms.
  int capture_timeout_ms = 15000;
  // T = now + margin: time for the command to reach every station, ms.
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
};

class CaptureServer {
 public:
  explicit CaptureServer(CaptureServerOptions options);
  ~CaptureServer();
  // Binds both endpoints; endpoints may use port 0 ("tcp://127.0.0.1:*"), see the bound_* calls.
  Status Bind();
  std::string bound_station_endpoint() const;
  std::string bound_operator_endpoint() const;
  // Serves until stop is set.
  void Run(const std::atomic<bool>& stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hair::service
