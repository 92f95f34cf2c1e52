// Faults a rig meets in a sitting, each injected for real: a node killed with SIGKILL in the
// middle of a capture, the server killed with SIGKILL while it writes a session, and a session
// store that runs out of space, and a job whose process dies. Real hair-server and hair-node processes over ZeroMQ TCP on
// loopback, simulated stations through the real OpenNI2 runtime, hairctl as the operator.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "common/io/session_store.h"
#include "tests/integration/child_process.h"
#include "tests/integration/rig_operator.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"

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
                                 "--heartbeat-timeout-ms", "3000", "--capture-timeout-ms", "20000"},
        (tmp_.path() / ("server" + std::to_string(server_starts_) + ".log")).string());
  }
  void StartNode(int station) {
    nodes_[size_t(station - 1)] =
        std::make_unique<ChildProcess>(testing::BuiltTool("node/hair-node").string(), testing::SimulatedNodeArgs(station, stations_, keys_),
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
  std::thread capture([&] { cap = Ctl("--timeout-ms 30000 capture --label killed-node --frames 32 --no-dslr", &code); });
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
                        "--timeout-ms", "30000", "capture", "--label", "crash-write", "--frames", "16", "--no-dslr"},
                       (tmp_.path() / "crash-capture.log").string());
  bool caught = false;
  for (int i = 0; i < 20000 && !caught; ++i) {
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
    json r = Ctl("--timeout-ms 5000 reconstruct --no-wait 20261216T000000Z-hair", &code);
    EXPECT_EQ(code, 0) << r.dump();
    return r.value("job_id", std::string());
  };
  const std::string first = start(), second = start();
  ASSERT_FALSE(first.empty() || second.empty());
  auto ended = [&](const std::string& id) {
    json j;
    for (int i = 0; i < 100; ++i) {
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
