// What the capture network's integration tests share: hair-node's arguments for a simulated
// station, hairctl as the operator (its --json answer parsed), and waiting for the stations to
// stream.
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "tests/integration/run_tool.h"
#include "tests/support/test_time.h"

namespace hair::testing {

// hair-node for station `station`, a simulated Kinect (300 strands, at SimFps()) and no DSLR, on
// CURVE keys made by `hair-keys rig --out keys`.
inline std::vector<std::string> SimulatedNodeArgs(int station, const std::string& stations_endpoint, const std::string& keys) {
  const std::string s = std::to_string(station);
  return {"--station",    s,
          "--server",     stations_endpoint,
          "--key",        keys + "/stations/station-" + s + ".key",
          "--server-key", keys + "/server.pub",
          "--camera",     "hairsim://station/" + s + "?strands=300&" + SimFpsQuery(),
          "--dslr",       "none"};
}

// hairctl --json ARGS as the operator (or with another key); its answer, or a discarded JSON
// value when it printed none. Without --timeout-ms in ARGS, hairctl waits its usual 3 s for the
// server, stretched by the test time scale.
inline nlohmann::json OperatorCtl(const std::string& operators_endpoint, const std::string& keys, const std::string& args, int* code = nullptr,
                                  const std::string& key = "") {
  const std::string k = key.empty() ? keys + "/operators/operator-1.key" : key;
  const std::string wait = args.find("--timeout-ms") == std::string::npos ? "--timeout-ms " + StretchedMsArg(3000) + " " : "";
  auto r = RunTool("server/tools/hairctl",
                   "--server " + operators_endpoint + " --key " + k + " --server-key " + keys + "/server.pub --json " + wait + args);
  if (code) *code = r.exit_code;
  return nlohmann::json::parse(r.out, nullptr, false);
}

// Waits until n stations stream, up to 40 s stretched (each node builds its scene before it says
// hello).
inline bool WaitForStreamingStations(const std::string& operators_endpoint, const std::string& keys, size_t n) {
  for (int i = 0; i < StretchedCount(80); ++i) {
    nlohmann::json s = OperatorCtl(operators_endpoint, keys, "--timeout-ms " + StretchedMsArg(1500) + " status");
    size_t streaming = 0;
    if (s.is_object() && s.value("ok", false))
      for (const auto& st : s["stations"]) streaming += st["state"] == "streaming";
    if (streaming == n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return false;
}

}  // namespace hair::testing
