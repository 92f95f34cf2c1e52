// hair-node: the capture daemon of one Kinect+DSLR station.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <csignal>

#include "common/core/logging.h"
#include "node/node_clock.h"
#include "node/station.h"

namespace {
std::atomic<bool> g_stop{false};
int64_t g_clock_step_ns = 0;
void OnSignal(int) { g_stop = true; }
void OnClockStepSignal(int) { hair::node::StepNodeClock(g_clock_step_ns); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-node: the capture daemon of one Kinect+DSLR station"};
  hair::node::StationOptions o;
  std::string log_level = "info";
  app.add_option("--station", o.station_id, "station number, 1 = front")->required();
  app.add_option("--server", o.server_endpoint, "the server's station endpoint");
  app.add_option("--camera", o.camera_uri, "OpenNI2 device URI, serial:SERIAL, .oni file, or hairsim://station/N?... (default: the first device)");
  app.add_option("--dslr", o.dslr, "auto (sim for a simulated station, else none), sim, none, gphoto2[:PORT] or v4l2[:/dev/videoN]");
  app.add_option("--ring-frames", o.ring_frames, "frames kept in the ring buffer");
  app.add_option("--heartbeat-ms", o.heartbeat_ms, "heartbeat interval");
  app.add_option("--preview-ms", o.preview_ms, "live preview interval for the web console (0: no previews)");
  app.add_option("--record", o.record_path, "also record the camera to this .oni file (plays back through OpenNI2's file driver)");
  app.add_option("--hostname", o.hostname, "name reported to the server (default: this host's)");
  app.add_option("--key", o.key_file, "this station's CURVE key pair (.key)");
  app.add_option("--server-key", o.server_key_file, "the server's public key (.pub)");
  app.add_flag("--insecure", o.insecure, "plaintext, for a closed test bench");
  double clock_step_ms = 0;
  app.add_option("--clock-step-ms", clock_step_ms,
                 "fault tests: each SIGUSR1 steps this node's clock by this much (negative: back), as a clock that jumps would; 0: SIGUSR1 is not caught")
      ->check(CLI::Range(-3.6e6, 3.6e6));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-node", log_level);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  if (clock_step_ms != 0) {
    g_clock_step_ns = int64_t(clock_step_ms * 1e6);
    std::signal(SIGUSR1, OnClockStepSignal);
    spdlog::info("station {}: SIGUSR1 steps this node's clock by {:+g} ms", o.station_id, clock_step_ms);
  }
  hair::Status s = hair::node::RunStation(o, g_stop);
  if (!s.ok()) {
    spdlog::error("{}", s.ToString());
    return 1;
  }
  return 0;
}
