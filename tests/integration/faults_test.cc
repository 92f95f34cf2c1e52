// Faults a rig meets in a sitting, each injected for real: a node killed with SIGKILL in the
// middle of a capture, the server killed with SIGKILL while it writes a session, a node clock
// that jumps a second, a session store that runs out of space, and a job whose process dies. Real hair-server and hair-node processes over ZeroMQ TCP on
// loopback, simulated stations through the real OpenNI2 runtime, hairctl as the operator.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <filesystem>
#include <fstream>
#include <thread>

#include "common/io/session_store.h"
#include "tests/integration/child_process.h"
#include "tests/integration/rig_operator.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::ChildProcess;
using testing::RunTool;
namespace fs = std::filesystem;

class Faults : public ::testing::Test {
 protected:
  void SetUp() override {
    keys_ = (tmp_.path() / "keys").string();
    auto k = RunTool("server/tools/hair-keys", "rig --out " + keys_ + " --stations 4 --operators 1");
    ASSERT_EQ(k.exit_code, 0) << k.out;
    int base = hair::testing::FreeTcpPorts(2);
    stations_ = "tcp://127.0.0.1:" + std::to_string(base);
    operators_ = "tcp://127.0.0.1:" + std::to_string(base + 1);
    sessions_ = tmp_.path() / "sessions";
    fs::create_directories(sessions_);
  }
  void StartServer() {
    ++server_starts_;
    server_ = std::make_unique<ChildProcess>(
        testing::BuiltTool("server/tools/hair-server").string(),
        std::vector<std::string>{"--keys", keys_, "--stations", stations_, "--operators", operators_, "--sessions", sessions_.string(),
                                 "--heartbeat-timeout-ms", testing::StretchedMsArg(3000), "--trigger-margin-ms", testing::StretchedMsArg(300), "--capture-timeout-ms",
                                 testing::StretchedMsArg(20000)},
        (tmp_.path() / ("server" + std::to_string(server_starts_) + ".log")).string());
  }
  void StartNode(int station, const std::vector<std::string>& extra_args = {}) {
    std::vector<std::string> args = testing::SimulatedNodeArgs(station, stations_, keys_);
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    nodes_[size_t(station - 1)] =
        std::make_unique<ChildProcess>(testing::BuiltTool("node/hair-node").string(), args,
                                       (tmp_.path() / ("node" + std::to_string(station) + "-" + std::to_string(++node_starts_) + ".log")).string());
  }
  void StartRig() {
    StartServer();
    for (int s = 1; s <= 4; ++s) StartNode(s);
  }
  json Ctl(const std::string& args, int* code = nullptr) { return testing::OperatorCtl(operators_, keys_, args, code); }
  bool WaitForStations(size_t n) { return testing::WaitForStreamingStations(operators_, keys_, n); }
  // Every session of the store verifies by sha256 against its manifest.
  void ExpectEverySessionVerifies() {
    for (const auto& dir : ListSessions(sessions_)) {
      auto v = VerifySession(dir);
      ASSERT_TRUE(v.ok()) << dir << ": " << v.status().ToString();
      EXPECT_TRUE(v->ok()) << dir << ": " << v->BriefReport();
    }
  }
  // The temporary folders of session writes in the store.
  std::vector<std::string> UnfinishedWrites() {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(sessions_)) {
      const std::string n = e.path().filename().string();
      if (!n.empty() && n[0] == '.' && n.ends_with(".tmp")) out.push_back(n);
    }
    return out;
  }
  std::string Logs() {
    std::string all = "server:\n" + (server_ ? server_->Log() : std::string());
    return all;
  }

  testing::ScopedTempDir tmp_{"hair-faults"};
  std::string keys_, stations_, operators_;
  fs::path sessions_;
  std::unique_ptr<ChildProcess> server_;
  std::array<std::unique_ptr<ChildProcess>, 4> nodes_;
  int server_starts_ = 0, node_starts_ = 0;
};

TEST_F(Faults, ANodeKilledInTheMiddleOfACaptureLeavesAPartialSessionAndRejoins) {
  StartRig();
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  // 32 frames take at least 1.07 s at 30 fps; station 2 dies with SIGKILL 0.4 s in.
  json cap;
  int code = -1;
  std::thread capture([&] { cap = Ctl("--timeout-ms " + testing::StretchedMsArg(30000) + " capture --label killed-node --frames 32 --no-dslr", &code); });
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  nodes_[1]->Kill();
  capture.join();
  ASSERT_EQ(code, 0) << cap.dump() << Logs();
  EXPECT_TRUE(cap["partial"].get<bool>()) << cap.dump();
  auto m = ReadManifest(cap["session"].get<std::string>());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_NE(m->Station(2), nullptr);
  EXPECT_FALSE(m->Station(2)->present);
  EXPECT_FALSE(m->Station(2)->missing_reason.empty());
  for (int s : {1, 3, 4}) {
    ASSERT_NE(m->Station(s), nullptr);
    EXPECT_TRUE(m->Station(s)->present) << "station " << s;
    EXPECT_EQ(m->Station(s)->depth_frames, 32) << "station " << s;
  }
  ExpectEverySessionVerifies();

  // The node comes back and the rig captures whole again.
  StartNode(2);
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  json whole = Ctl("capture --label after-restart --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << whole.dump() << Logs();
  EXPECT_FALSE(whole["partial"].get<bool>()) << whole.dump();
  ExpectEverySessionVerifies();
}

TEST_F(Faults, TheServerKilledWhileWritingASessionLeavesNoHalfSessionAfterARestart) {
  StartRig();
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  int code = -1;
  json first = Ctl("capture --label before-the-crash --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << first.dump() << Logs();

  // The next capture's write is caught in the act: the server is killed as soon as its
  // temporary folder appears.
  ChildProcess capture(testing::BuiltTool("server/tools/hairctl").string(),
                       {"--server", operators_, "--key", keys_ + "/operators/operator-1.key", "--server-key", keys_ + "/server.pub", "--json",
                        "--timeout-ms", testing::StretchedMsArg(30000), "capture", "--label", "crash-write", "--frames", "16", "--no-dslr"},
                       (tmp_.path() / "crash-capture.log").string());
  bool caught = false;
  for (int i = 0; i < testing::StretchedCount(20000) && !caught; ++i) {
    if (!UnfinishedWrites().empty()) {
      server_->Kill();
      caught = true;
    } else {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  capture.Kill();
  ASSERT_TRUE(caught) << "the capture's write never started" << Logs();
  EXPECT_FALSE(UnfinishedWrites().empty()) << "killed mid-write, the temporary folder is still there";
  for (const auto& dir : ListSessions(sessions_)) EXPECT_EQ(dir.filename().string().find("crash-write"), std::string::npos) << dir;

  // After a restart: the unfinished write is gone, every earlier session verifies, the nodes
  // come back by themselves and the rig captures again.
  StartServer();
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  EXPECT_TRUE(UnfinishedWrites().empty());
  EXPECT_NE(server_->Log().find("removed the unfinished write of session"), std::string::npos) << Logs();
  ASSERT_EQ(ListSessions(sessions_).size(), 1u);
  ExpectEverySessionVerifies();
  json after = Ctl("capture --label after-the-crash --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << after.dump() << Logs();
  EXPECT_EQ(ListSessions(sessions_).size(), 2u);
  ExpectEverySessionVerifies();
}

// The frames' server-clock time minus their device time, ms, averaged over a station's frames.
// On one machine the simulated device clock is the host's monotonic clock from the stream's
// start, and so is the server's clock: the relation is a constant of the stream, and a capture
// whose relation moved by d had frames d later than their reported times.
double DeviceToServerMs(const ManifestStation& s) {
  double sum = 0;
  for (size_t k = 0; k < s.frame_server_times_ns.size(); ++k)
    sum += double(s.frame_server_times_ns[k] - int64_t(s.frame_device_timestamps_us[k]) * 1000) * 1e-6;
  return s.frame_server_times_ns.empty() ? 0 : sum / double(s.frame_server_times_ns.size());
}

// A node clock that jumps a second, ahead at station 2 and back at station 3 (hair-node
// --clock-step-ms and SIGUSR1: the node's own clock jumps, the machine's does not). The clock
// sync sees the step and restarts, the heartbeats carry the new offset within a bounded time, and
// the captures after it keep their skew bound, both as reported and against the device clock.
TEST_F(Faults, ANodeClockThatJumpsASecondIsResyncedAndLaterCapturesKeepTheirSkewBound) {
  StartServer();
  for (int s = 1; s <= 4; ++s)
    StartNode(s, {"--heartbeat-ms", "200", "--clock-step-ms", s == 2 ? "1000" : s == 3 ? "-1000" : "0"});
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  // Half a frame period (at 30 fps, or the lower rate under a sanitizer), plus 2 ms for the clock
  // error on loopback, as capture_network_test.
  const double kSkewBoundMs = testing::SkewBoundMs();
  auto capture = [&](const std::string& label) {
    int code = -1;
    json cap = Ctl("capture --label " + label + " --frames 4 --no-dslr", &code);
    EXPECT_EQ(code, 0) << cap.dump() << Logs();
    EXPECT_FALSE(cap.value("partial", true)) << cap.dump();
    auto m = ReadManifest(cap.value("session", std::string()));
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    std::map<int, ManifestStation> out;
    if (m.ok())
      for (const auto& s : m->stations) {
        EXPECT_TRUE(s.present) << label << ", station " << s.station_id << ": " << s.missing_reason;
        EXPECT_LE(s.max_skew_ms, kSkewBoundMs) << label << ", station " << s.station_id;
        EXPECT_EQ(s.frame_server_times_ns.size(), 4u);
        out[s.station_id] = s;
      }
    return out;
  };
  std::map<int, ManifestStation> before = capture("before-the-jump");
  ASSERT_EQ(before.size(), 4u);

  nodes_[1]->Signal(SIGUSR1);
  nodes_[2]->Signal(SIGUSR1);
  const auto jumped = std::chrono::steady_clock::now();
  // Recovered: the server sees station 2's clock 1000 ms behind its own and station 3's 1000 ms
  // ahead (clock_offset_ms is server minus node), within 2 ms.
  auto offsets_recovered = [&] {
    json st = Ctl("--timeout-ms " + testing::StretchedMsArg(2000) + " status");
    if (!st.is_object() || !st.contains("stations")) return false;
    int good = 0;
    for (const auto& s : st["stations"]) {
      const double want = s["station"] == 2 ? -1000.0 : s["station"] == 3 ? 1000.0 : 0.0;
      good += std::abs(s.value("clock_offset_ms", 1e9) - want) < 2.0;
    }
    return good == 4;
  };
  double recovery_s = -1;
  while (std::chrono::steady_clock::now() - jumped < std::chrono::seconds(60)) {
    if (offsets_recovered()) {
      recovery_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - jumped).count();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::printf("clock jump of +-1 s: the server saw the new offsets %.2f s after it\n", recovery_s);
  ASSERT_GE(recovery_s, 0) << "the clock sync never recovered" << Logs() << nodes_[1]->Log();
  // The next ping (0.5 s), the next heartbeat (0.2 s), and hairctl's status calls under load
  // (0.7-1.7 s seen on 2 loaded cores); without the restart the window's 64 samples at 0.5 s
  // would hold the old offset in the fit for 32 s.
  EXPECT_LT(recovery_s, 5.0);
  EXPECT_NE(nodes_[1]->Log().find("the node clock stepped by +"), std::string::npos) << nodes_[1]->Log();
  EXPECT_NE(nodes_[2]->Log().find("the node clock stepped by -"), std::string::npos) << nodes_[2]->Log();

  // The ring's frames were stamped on the node clock when they were read: on a step the node
  // re-stamps them on the device clock's new offset (at once on a step back, after the ten frames
  // that show a step ahead, while a capture waits for its frames), so the captures start as soon
  // as the sync has recovered. (Before, a capture 0.2 s after the recovery took frames from
  // before a step back, 1 s off.)
  double worst_move_ms = 0, worst_skew_ms = 0;
  for (int k = 0; k < 3; ++k) {
    std::map<int, ManifestStation> after = capture("after-the-jump-" + std::to_string(k));
    ASSERT_EQ(after.size(), 4u);
    for (int s = 1; s <= 4; ++s) {
      // The frames' relation to the device clock is what it was before the jump, to within half a
      // frame period, so the same frames are picked: the sync error (under 1 ms on loopback) and
      // the device-clock mapping's smallest read delay in its window (up to 8.4 ms seen under
      // load, on a station whose clock did not jump as well as on one whose clock did).
      const double moved_ms = DeviceToServerMs(after[s]) - DeviceToServerMs(before[s]);
      EXPECT_LT(std::abs(moved_ms), testing::HalfFramePeriodMs()) << "capture " << k << ", station " << s;
      worst_move_ms = std::max(worst_move_ms, std::abs(moved_ms));
      worst_skew_ms = std::max(worst_skew_ms, after[s].max_skew_ms);
    }
  }
  std::printf("3 captures after the jump: max skew %.2f ms, frames moved against the device clock by at most %.2f ms\n", worst_skew_ms,
              worst_move_ms);
  EXPECT_NE(nodes_[1]->Log().find("the node clock stepped ahead of the device clock"), std::string::npos) << nodes_[1]->Log();
  EXPECT_NE(nodes_[2]->Log().find("the node clock stepped back against the device clock"), std::string::npos) << nodes_[2]->Log();
  ExpectEverySessionVerifies();
}

// A reconstruct job whose process is killed: the job fails with the reason, and the server runs
// the next one. The job's executable stands in for hair-reconstruct: a script that reports its
// first stage and then dies of SIGKILL the first time, and finishes the second time.
TEST_F(Faults, AJobWhoseProcessDiesFailsWithTheReasonAndTheNextJobRuns) {
  const fs::path script = tmp_.path() / "dies-once.sh";
  const fs::path marker = tmp_.path() / "died-once";
  {
    std::ofstream f(script);
    f << "#!/bin/sh\n"
      << "echo '{\"event\":\"stage\",\"stage\":\"fuse\",\"index\":1,\"count\":6,\"state\":\"running\",\"time_s\":0}'\n"
      << "if [ ! -f " << marker << " ]; then touch " << marker << "; kill -9 $$; fi\n"
      << "echo '{\"event\":\"done\",\"out\":\"/r\",\"summary\":\"/r/summary.json\",\"reused\":[],\"time_s\":0.1}'\n";
  }
  fs::permissions(script, fs::perms::owner_all);
  // A hair session and a rig in the stores, as a capture and a calibration would have left them.
  auto w = SessionWriter::Begin(sessions_, "20261216T000000Z-hair");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  SessionManifest m;
  m.label = "hair";
  ASSERT_TRUE(w->Commit(m).ok());
  fs::create_directories(tmp_.path() / "calibrations");
  std::ofstream(tmp_.path() / "calibrations" / "rig-a.yaml") << "stations: []\n";
  server_ = std::make_unique<ChildProcess>(
      testing::BuiltTool("server/tools/hair-server").string(),
      std::vector<std::string>{"--keys", keys_, "--stations", stations_, "--operators", operators_, "--sessions", sessions_.string(),
                               "--calibrations", (tmp_.path() / "calibrations").string(), "--reconstruct-exe", script.string()},
      (tmp_.path() / "server-jobs.log").string());
  auto start = [&] {
    int code = -1;
    json r = Ctl("--timeout-ms " + testing::StretchedMsArg(5000) + " reconstruct --no-wait 20261216T000000Z-hair", &code);
    EXPECT_EQ(code, 0) << r.dump();
    return r.value("job_id", std::string());
  };
  const std::string first = start(), second = start();
  ASSERT_FALSE(first.empty() || second.empty());
  auto ended = [&](const std::string& id) {
    json j;
    for (int i = 0; i < testing::StretchedCount(100); ++i) {
      j = Ctl("job " + id);
      const std::string state = j.value("state", "");
      if (state == "failed" || state == "succeeded" || state == "cancelled") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return j;
  };
  json died = ended(first);
  EXPECT_EQ(died.value("state", ""), "failed") << died.dump();
  EXPECT_EQ(died.value("stage", ""), "fuse") << "the stage it died in: " << died.dump();
  EXPECT_NE(died.dump().find("was killed by signal 9"), std::string::npos) << died.dump();
  json next = ended(second);
  EXPECT_EQ(next.value("state", ""), "succeeded") << next.dump() << server_->Log();
}

// A tmpfs of 48 MB as the session store; a filler file takes the space, as other data would.
class FullDisk : public Faults {
 protected:
  void SetUp() override {
    Faults::SetUp();
    if (mount("tmpfs", sessions_.c_str(), "tmpfs", 0, "size=48m") != 0)
      GTEST_SKIP() << "cannot mount a tmpfs on " << sessions_ << " (" << std::strerror(errno) << "): this test needs root";
    mounted_ = true;
  }
  void TearDown() override {
    server_.reset();
    for (auto& n : nodes_) n.reset();
    if (mounted_) umount2(sessions_.c_str(), MNT_DETACH);
  }
  // Writes a filler until the store is full, then frees keep_bytes of it.
  void FillLeaving(size_t keep_bytes) {
    std::ofstream f(sessions_ / "filler.bin", std::ios::binary);
    std::vector<char> block(1 << 16, 'x');
    while (f.write(block.data(), std::streamsize(block.size()))) {
    }
    f.close();
    const auto size = fs::file_size(sessions_ / "filler.bin");
    fs::resize_file(sessions_ / "filler.bin", size > keep_bytes ? size - keep_bytes : 0);
  }
  bool mounted_ = false;
};

TEST_F(FullDisk, ACaptureFailsClearlyTheServerKeepsRunningAndTheNextCaptureWorks) {
  StartRig();
  ASSERT_TRUE(WaitForStations(4)) << Logs();
  int code = -1;
  json first = Ctl("capture --label with-space --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << first.dump() << Logs();
  ExpectEverySessionVerifies();

  FillLeaving(64 * 1024);
  json full = Ctl("capture --label no-space --frames 4 --no-dslr", &code);
  EXPECT_NE(code, 0) << full.dump();
  const std::string message = full.dump();
  EXPECT_NE(message.find("No space left on device"), std::string::npos) << message;
  EXPECT_NE(message.find("no-space"), std::string::npos) << "the message names the session: " << message;
  EXPECT_TRUE(UnfinishedWrites().empty()) << "a failed write leaves nothing behind";
  ASSERT_EQ(ListSessions(sessions_).size(), 1u);
  ExpectEverySessionVerifies();
  json status = Ctl("status", &code);
  EXPECT_EQ(code, 0) << "the server keeps running: " << status.dump();

  fs::remove(sessions_ / "filler.bin");
  json again = Ctl("capture --label space-again --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << again.dump() << Logs();
  EXPECT_FALSE(again["partial"].get<bool>());
  EXPECT_EQ(ListSessions(sessions_).size(), 2u);
  ExpectEverySessionVerifies();
}

}  // namespace
}  // namespace hair
