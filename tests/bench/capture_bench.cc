// Benchmark: the capture network's throughput with four simulated stations on loopback, as real
// processes (hair-server, four hair-node, hairctl) over CURVE-encrypted ZeroMQ.
//  1. Acquisition: each node's depth frame rate and dropped frames over a quiet window.
//  2. Full captures (4 x depth + count + Kinect RGB + a 4752x3168 DSLR JPEG): from the trigger T
//     to the session fsynced on the server's disk, and the bytes on the wire.
//  Peers in the same run: the same bytes pushed through a bare ZeroMQ PUSH/PULL pair on loopback
//  (the transport's floor), the depth as raw 16-bit pixels and as PNG instead of our codec, and
//  a gigabit link's time for the capture's bytes.
//
//   capture_bench [--seconds 60] [--captures 3] [--keep-logs DIR]
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <thread>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/geometry/depth.h"
#include "common/io/session_store.h"
#include "tests/integration/child_process.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"

namespace {

using hair::testing::ChildProcess;
using hair::testing::RunTool;
using nlohmann::json;
namespace fs = std::filesystem;

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::vector<uint8_t> ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// Seconds to push `bytes` in four messages through a fresh PUSH/PULL pair over loopback TCP.
double BareZmqSeconds(size_t bytes, int port) {
  zmq::context_t ctx(1);
  zmq::socket_t pull(ctx, zmq::socket_type::pull), push(ctx, zmq::socket_type::push);
  pull.bind("tcp://127.0.0.1:" + std::to_string(port));
  push.connect("tcp://127.0.0.1:" + std::to_string(port));
  std::vector<char> part(bytes / 4, 'x');
  // One warm-up message so that the connection is up before timing.
  push.send(zmq::buffer("w", 1));
  zmq::message_t m;
  (void)pull.recv(m);
  double t0 = Now();
  std::thread sender([&] {
    for (int i = 0; i < 4; ++i) push.send(zmq::buffer(part.data(), part.size()));
  });
  for (int i = 0; i < 4; ++i) (void)pull.recv(m);
  double t = Now() - t0;
  sender.join();
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  double window_s = 60;
  int captures = 3;
  std::string keep_logs;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--seconds")
      window_s = std::atof(argv[i + 1]);
    else if (a == "--captures")
      captures = std::atoi(argv[i + 1]);
    else if (a == "--keep-logs")
      keep_logs = argv[i + 1];
    else {
      std::fprintf(stderr, "usage: capture_bench [--seconds 60] [--captures 3] [--keep-logs DIR]\n");
      return 2;
    }
  }
  hair::testing::ScopedTempDir tmp("hair-capture-bench");
  std::printf("logs and sessions in %s (removed at exit; --keep-logs DIR keeps the logs)\n", tmp.path().c_str());
  const std::string keys = (tmp.path() / "keys").string();
  if (RunTool("server/tools/hair-keys", "rig --out " + keys + " --stations 4 --operators 1").exit_code != 0) {
    std::fprintf(stderr, "capture_bench: hair-keys failed\n");
    return 1;
  }
  const int base = hair::testing::FreeTcpPorts(3);
  const std::string stations = "tcp://127.0.0.1:" + std::to_string(base), operators = "tcp://127.0.0.1:" + std::to_string(base + 1);
  ChildProcess server(hair::testing::BuiltTool("server/tools/hair-server").string(),
                      {"--keys", keys, "--stations", stations, "--operators", operators, "--sessions", (tmp.path() / "sessions").string(),
                       "--capture-timeout-ms", "30000"},
                      (tmp.path() / "server.log").string());
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (int s = 1; s <= 4; ++s)
    nodes.push_back(std::make_unique<ChildProcess>(
        hair::testing::BuiltTool("node/hair-node").string(),
        std::vector<std::string>{"--station", std::to_string(s), "--server", stations, "--key",
                                 keys + "/stations/station-" + std::to_string(s) + ".key", "--server-key", keys + "/server.pub", "--camera",
                                 "hairsim://station/" + std::to_string(s) + "?strands=3000&style=wavy"},
        (tmp.path() / ("node" + std::to_string(s) + ".log")).string()));
  auto ctl = [&](const std::string& args) {
    auto r = RunTool("server/tools/hairctl",
                     "--server " + operators + " --key " + keys + "/operators/operator-1.key --server-key " + keys + "/server.pub --json " + args);
    return json::parse(r.out, nullptr, false);
  };
  json status;
  for (int i = 0; i < 240; ++i) {
    status = ctl("status");
    int n = 0;
    if (status.is_object() && status.value("ok", false))
      for (const auto& s : status["stations"]) n += s["state"] == "streaming";
    if (n == 4) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  // A warm-up capture: the DSLR views are rendered once at start-up and the first capture waits for them.
  json warm = ctl("capture --label warm-up --frames 8");
  if (!warm.is_object() || warm.value("partial", true)) {
    std::fprintf(stderr, "capture_bench: the warm-up capture failed: %s\n%s\n", warm.dump().c_str(), server.Log().c_str());
    return 1;
  }

  // 1. Acquisition over a quiet window.
  std::map<int, uint64_t> dropped0;
  const json st0 = ctl("status");
  if (!st0.is_object() || !st0.contains("stations")) {
    std::fprintf(stderr, "capture_bench: no status from the server: %s\n", st0.dump().c_str());
    return 1;
  }
  for (const auto& s : st0["stations"]) dropped0[s["station"]] = s["frames_dropped"];
  const double t0 = Now();
  std::this_thread::sleep_for(std::chrono::duration<double>(window_s));
  const json st1 = ctl("status");
  if (!st1.is_object() || !st1.contains("stations")) {
    std::fprintf(stderr, "capture_bench: no status from the server: %s\n", st1.dump().c_str());
    return 1;
  }
  const double minutes = (Now() - t0) / 60;
  std::printf("== acquisition: 4 simulated stations at 30 fps for %.0f s (each node reads depth and colour through OpenNI2)\n", minutes * 60);
  std::printf("%-8s %8s %10s %14s\n", "station", "fps", "dropped", "dropped/min");
  double worst_drop_rate = 0;
  for (const auto& s : st1["stations"]) {
    const uint64_t d = s["frames_dropped"].get<uint64_t>() - dropped0[s["station"]];
    worst_drop_rate = std::max(worst_drop_rate, d / minutes);
    std::printf("%-8d %8.1f %10llu %14.2f\n", s["station"].get<int>(), s["fps"].get<double>(), (unsigned long long)d, d / minutes);
  }

  // 2. Full captures.
  std::printf("\n== full captures: 4 x (depth, depth count, Kinect RGB, 4752x3168 DSLR JPEG), 8 frames each\n");
  std::printf("%-9s %16s %14s %12s\n", "capture", "T to disk (s)", "hairctl (s)", "wire MB");
  std::vector<double> to_disk;
  uint64_t wire = 0;
  fs::path last_session;
  for (int k = 0; k < captures; ++k) {
    double t = Now();
    json c = ctl("capture --label bench-" + std::to_string(k) + " --frames 8");
    double rt = Now() - t;
    if (!c.is_object() || c.value("partial", true)) {
      std::fprintf(stderr, "capture_bench: capture %d failed: %s\n", k, c.dump().c_str());
      return 1;
    }
    to_disk.push_back(c["trigger_to_disk_s"]);
    wire = c["wire_bytes"];
    last_session = c["session"].get<std::string>();
    std::printf("%-9d %16.3f %14.3f %12.2f\n", k, to_disk.back(), rt, wire / 1e6);
  }
  std::sort(to_disk.begin(), to_disk.end());
  const double median = to_disk[to_disk.size() / 2];

  // Peers: the same bytes through bare ZeroMQ; the depth in other encodings.
  const double bare = BareZmqSeconds(wire, base + 2);
  size_t ours = 0, png = 0, raw = 0;
  for (int s = 1; s <= 4; ++s) {
    auto bytes = ReadFile(last_session / ("station-" + std::to_string(s)) / "depth.png");
    auto d = hair::DecodeDepthPng(bytes, hair::kSessionDepthUnitM);
    if (!d.ok()) continue;
    ours += hair::EncodeDepthLossless(*d).size();
    png += bytes.size();
    raw += d->data.size() * 2;
  }
  const double gigabit_s = wire * 8 / 1e9;
  std::printf("\n== the wire\n");
  std::printf("bytes per capture          %10.2f MB  (depth in our codec: %.2f MB of it)\n", wire / 1e6, ours / 1e6);
  std::printf("  with depth as PNG        %10.2f MB\n", (wire - ours + png) / 1e6);
  std::printf("  with depth as raw 16-bit %10.2f MB\n", (wire - ours + raw) / 1e6);
  std::printf("gigabit link time          %10.3f s   (%.1f %% of the 2 s budget)\n", gigabit_s, 100 * gigabit_s / 2);
  std::printf("bare ZeroMQ, same bytes    %10.3f s   (loopback transport floor)\n", bare);
  std::printf("\n== against the goals\n");
  std::printf("worst drop rate            %10.2f /min  (goal < 1)   %s\n", worst_drop_rate, worst_drop_rate < 1 ? "met" : "NOT met");
  std::printf("median T to disk           %10.3f s     (goal <= 2)  %s\n", median, median <= 2 ? "met" : "NOT met");
  json summary{{"window_s", minutes * 60},
               {"worst_drops_per_min", worst_drop_rate},
               {"median_trigger_to_disk_s", median},
               {"wire_bytes", wire},
               {"depth_codec_bytes", ours},
               {"depth_png_bytes", png},
               {"depth_raw_bytes", raw},
               {"gigabit_s", gigabit_s},
               {"bare_zmq_s", bare}};
  std::printf("%s\n", summary.dump().c_str());
  if (!keep_logs.empty()) {
    fs::create_directories(keep_logs);
    for (const auto& e : fs::directory_iterator(tmp.path()))
      if (e.path().extension() == ".log") fs::copy_file(e.path(), fs::path(keep_logs) / e.path().filename(), fs::copy_options::overwrite_existing);
  }
  return 0;
}
