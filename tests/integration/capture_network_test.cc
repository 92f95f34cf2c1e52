// The capture network as it runs on a rig: hair-server and four hair-node processes over real
// ZeroMQ TCP sockets on loopback, simulated stations through the real OpenNI2 runtime, hairctl
// as the operator. Sessions land on disk and verify.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <sstream>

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

class CaptureNetwork : public ::testing::Test {
 protected:
  void SetUp() override {
    keys_ = (tmp_.path() / "keys").string();
    auto k = RunTool("server/tools/hair-keys", "rig --out " + keys_ + " --stations 4 --operators 1");
    ASSERT_EQ(k.exit_code, 0) << k.out;
    int base = hair::testing::FreeTcpPorts(2);
    stations_ = "tcp://127.0.0.1:" + std::to_string(base);
    operators_ = "tcp://127.0.0.1:" + std::to_string(base + 1);
    server_ = std::make_unique<ChildProcess>(
        testing::BuiltTool("server/tools/hair-server").string(),
        std::vector<std::string>{"--keys", keys_, "--stations", stations_, "--operators", operators_, "--sessions",
                                 (tmp_.path() / "sessions").string(), "--heartbeat-timeout-ms", testing::StretchedMsArg(1500), "--trigger-margin-ms", testing::StretchedMsArg(300), "--capture-timeout-ms",
                                 testing::StretchedMsArg(5000)},
        (tmp_.path() / "server.log").string());
    for (int s = 1; s <= 4; ++s) StartNode(s, s);
  }
  void StartNode(int slot, int station) {
    nodes_[size_t(slot - 1)] =
        std::make_unique<ChildProcess>(testing::BuiltTool("node/hair-node").string(), testing::SimulatedNodeArgs(station, stations_, keys_),
                                       (tmp_.path() / ("node" + std::to_string(slot) + ".log")).string());
  }
  json Ctl(const std::string& args, int* code = nullptr, const std::string& key = "") {
    return testing::OperatorCtl(operators_, keys_, args, code, key);
  }
  bool WaitForStations(size_t n) { return testing::WaitForStreamingStations(operators_, keys_, n); }

  testing::ScopedTempDir tmp_{"hair-net"};
  std::string keys_, stations_, operators_;
  std::unique_ptr<ChildProcess> server_;
  std::array<std::unique_ptr<ChildProcess>, 5> nodes_;
};

TEST_F(CaptureNetwork, SynchronisedCapturePartialCaptureDuplicatesAndReconnects) {
  // hairctl watch runs through the whole test and must see what the test does.
  ChildProcess watch(testing::BuiltTool("server/tools/hairctl").string(),
                     {"--server", operators_, "--key", keys_ + "/operators/operator-1.key", "--server-key", keys_ + "/server.pub", "--json", "watch",
                      "--interval-ms", "300"},
                     (tmp_.path() / "watch.log").string());
  ASSERT_TRUE(WaitForStations(4)) << server_->Log();
  json status = Ctl("status");
  ASSERT_EQ(status["stations"].size(), 4u);
  EXPECT_EQ(status["stations"][0]["devices"].size(), 3u);                            // depth, RGB and IR; no DSLR with --dslr none
  EXPECT_LT(std::abs(status["stations"][0]["clock_offset_ms"].get<double>()), 1.0);  // one machine, one clock

  int code = 0;
  json cap = Ctl("capture --label net-full --frames 8 --no-dslr", &code);
  ASSERT_EQ(code, 0) << cap.dump() << server_->Log();
  EXPECT_FALSE(cap["partial"].get<bool>()) << cap.dump();
  ASSERT_EQ(cap["skews"].size(), 4u);
  for (const auto& s : cap["skews"]) {
    EXPECT_TRUE(s["present"].get<bool>()) << s.dump();
    // Half a frame period (at 30 fps, or the lower rate under a sanitizer), plus 2 ms for the
    // clock error (device-to-node mapping and node-to-server sync on loopback).
    EXPECT_LE(s["max_skew_ms"].get<double>(), testing::SkewBoundMs()) << "station " << s["station"];
  }
  std::string session = cap["session"];
  auto v = VerifySession(session);
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  auto m = ReadManifest(session);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->stations.size(), 4u);
  EXPECT_EQ(m->stations[0].depth_frames, 8);
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(session) / "station-3" / "depth.png"));
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(session) / "station-3" / "kinect_rgb.png"));

  // A second node claiming station 2 is refused with a clear message.
  // The node builds its scene before it says hello: up to 30 s on a loaded machine.
  StartNode(5, 2);
  for (int i = 0; i < testing::StretchedCount(300) && nodes_[4]->Log().find("already connected") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_NE(nodes_[4]->Log().find("already connected"), std::string::npos) << nodes_[4]->Log();
  nodes_[4]->Stop();

  // Station 4 goes away: the next capture is saved as partial and names it.
  nodes_[3]->Stop();
  json partial = Ctl("capture --label net-partial --frames 4 --no-dslr", &code);
  ASSERT_EQ(code, 0) << partial.dump();
  EXPECT_TRUE(partial["partial"].get<bool>());
  auto pm = ReadManifest(partial["session"].get<std::string>());
  ASSERT_TRUE(pm.ok());
  const ManifestStation* s4 = pm->Station(4);
  ASSERT_NE(s4, nullptr);
  EXPECT_FALSE(s4->present);
  EXPECT_FALSE(s4->missing_reason.empty());
  EXPECT_TRUE(pm->Station(1)->present);

  // The heartbeat timeout marks it lost; a restarted node resumes.
  std::this_thread::sleep_for(std::chrono::milliseconds(testing::StretchedMs(2000)));
  json lost = Ctl("status");
  ASSERT_EQ(lost["stations"].size(), 4u);
  EXPECT_EQ(lost["stations"][3]["state"], "LOST");
  StartNode(4, 4);
  EXPECT_TRUE(WaitForStations(4)) << server_->Log();

  json sessions = Ctl("sessions");
  EXPECT_EQ(sessions["sessions"].size(), 2u);

  // The watch saw station 4 go lost and come back, and both sessions appear, one as partial.
  std::this_thread::sleep_for(std::chrono::milliseconds(testing::StretchedMs(800)));
  watch.Stop();
  std::vector<json> events;
  std::istringstream lines(watch.Log());
  for (std::string line; std::getline(lines, line);) events.push_back(json::parse(line, nullptr, false));
  auto saw = [&](auto pred) { return std::any_of(events.begin(), events.end(), pred); };
  EXPECT_TRUE(saw([](const json& e) { return e.is_object() && e["event"] == "watching"; })) << watch.Log();
  auto lost_at = std::find_if(events.begin(), events.end(),
                              [](const json& e) { return e.is_object() && e["event"] == "station" && e["station"] == 4 && e["state"] == "LOST"; });
  ASSERT_NE(lost_at, events.end()) << watch.Log();
  EXPECT_TRUE(std::any_of(lost_at, events.end(), [](const json& e) {
    return e.is_object() && e["event"] == "station" && e["station"] == 4 && e["state"] == "streaming";
  })) << watch.Log();
  EXPECT_TRUE(saw([](const json& e) { return e.is_object() && e["event"] == "session" && !e["partial"].get<bool>(); })) << watch.Log();
  EXPECT_TRUE(saw([](const json& e) { return e.is_object() && e["event"] == "session" && e["partial"].get<bool>(); })) << watch.Log();

  // CURVE: a key the server does not list, and a station's key on the operator endpoint, get no
  // answer (ZAP refuses the handshake) and the server logs who was refused.
  ASSERT_EQ(RunTool("server/tools/hair-keys", "generate --out " + keys_ + "/stranger --name stranger").exit_code, 0);
  int stranger_code = 0, station_code = 0;
  json stranger = Ctl("--timeout-ms 1500 status", &stranger_code, keys_ + "/stranger/stranger.key");
  json as_station = Ctl("--timeout-ms 1500 sessions", &station_code, keys_ + "/stations/station-1.key");
  EXPECT_EQ(stranger_code, 2) << stranger.dump();
  EXPECT_EQ(station_code, 2) << as_station.dump();
  EXPECT_NE(server_->Log().find("on the operators endpoint"), std::string::npos) << server_->Log();
}

TEST(HairServer, RefusesToStartWithoutKeysUnlessInsecure) {
  auto r = RunTool("server/tools/hair-server", "--stations tcp://127.0.0.1:0 --operators tcp://127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 1);
}

TEST(HairNode, AMissingStillCameraIsAClearErrorBeforeAnythingStarts) {
  auto v4l2 = RunTool("node/hair-node", "--station 1 --insecure --camera 'hairsim://station/1?strands=10' --dslr v4l2:/dev/video-hair-none", true);
  EXPECT_EQ(v4l2.exit_code, 1);
  EXPECT_NE(v4l2.out.find("/dev/video-hair-none: open failed"), std::string::npos) << v4l2.out;
  // libgphoto2's usb1 port driver, which it opens and closes for each lookup, keeps its empty
  // device lists (tests/sanitizers/lsan.supp). Under ASan, LeakSanitizer matches those leaks to
  // the suppressed callers only from whole malloc stacks, as for the Gphoto2 unit tests
  // (FULL_LEAK_STACKS): this node gets them, the daemons of the other tests here do not.
  const char* lsan = std::getenv("LSAN_OPTIONS");
  const std::string lsan_before = lsan ? lsan : "";
  if (lsan) ::setenv("LSAN_OPTIONS", (lsan_before + ":fast_unwind_on_malloc=0").c_str(), 1);
  auto gp = RunTool("node/hair-node", "--station 1 --insecure --camera 'hairsim://station/1?strands=10' --dslr gphoto2:usb:999,999", true);
  if (lsan) ::setenv("LSAN_OPTIONS", lsan_before.c_str(), 1);
  EXPECT_EQ(gp.exit_code, 1) << gp.out;
  EXPECT_NE(gp.out.find("usb:999,999"), std::string::npos) << gp.out;
  auto bad = RunTool("node/hair-node", "--station 1 --insecure --dslr canon", true);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("gphoto2[:PORT]"), std::string::npos) << bad.out;
}

TEST(Hairctl, UnreachableServerFailsWithinSeconds) {
  auto t0 = std::chrono::steady_clock::now();
  auto r = RunTool("server/tools/hairctl", "--server tcp://127.0.0.1:9 --insecure --timeout-ms 2000 --json status");
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_LT(secs, 5.0);
  EXPECT_NE(r.out.find("no reply"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace hair
