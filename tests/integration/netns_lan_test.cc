// The capture network on a five-host LAN: deploy/netns-lan.sh puts hair-server and four hair-node
// daemons in their own network namespaces, joined by veth pairs to a bridge, and hairctl captures
// over it. Where namespaces cannot be made (no root, no CAP_SYS_ADMIN, no iproute2) the test says
// why and is skipped.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/io/session_store.h"
#include "tests/integration/run_tool.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;

struct Shell {
  int exit_code = -1;
  std::string out;
};
Shell Sh(const std::string& cmd) {
  Shell r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class NetnsLan : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string prefix = "hairt" + std::to_string(getpid() % 100000);
    env_ = "HAIR_NETNS_PREFIX=" + prefix + " HAIR_BUILD=" + std::string(HAIR_BINARY_DIR) + " HAIR_NETNS_DIR=" + tmp_.path().string() +
           " HAIR_NETNS_CAMERA_QUERY='strands=300&" + testing::SimFpsQuery() + "' HAIR_NETNS_SERVER_ARGS='--capture-timeout-ms " + testing::StretchedMsArg(15000) +
           " --heartbeat-timeout-ms " + testing::StretchedMsArg(3000) + " --trigger-margin-ms " + testing::StretchedMsArg(300) + "'";
    script_ = std::string(HAIR_SOURCE_DIR) + "/deploy/netns-lan.sh";
    Shell check = Sh(env_ + " bash " + script_ + " check");
    if (check.exit_code == 77) GTEST_SKIP() << "network namespaces are unavailable here, so the five-host LAN test cannot run: " << check.out;
    ASSERT_EQ(check.exit_code, 0) << check.out;
    Shell up = Sh(env_ + " bash " + script_ + " up");
    ASSERT_EQ(up.exit_code, 0) << up.out;
    made_ = true;
    Shell start = Sh(env_ + " bash " + script_ + " start");
    ASSERT_EQ(start.exit_code, 0) << start.out;
  }
  void TearDown() override {
    if (made_) Sh(env_ + " bash " + script_ + " down");
  }
  // hairctl waits its --timeout-ms, and a capture a minute longer: as long as hair-server's
  // capture timeout, stretched like it.
  Shell Ctl(const std::string& args) { return Sh(env_ + " bash " + script_ + " ctl --json --timeout-ms " + testing::StretchedMsArg(15000) + " " + args); }

  // The ends of the daemons' logs, for a failure message, and a sanitizer's first report in full
  // (a report that stopped a daemon is longer than the end shown).
  std::string Logs() {
    std::string out;
    for (const std::string name : {"hair-server", "hair-node-1", "hair-node-2", "hair-node-3", "hair-node-4"}) {
      const std::string log = (tmp_.path() / (name + ".log")).string();
      out += "\n--- " + name + ".log, its last 40 lines:\n" + Sh("tail -n 40 " + log + " 2>&1").out;
      const std::string report =
          Sh("sed -n '/WARNING: ThreadSanitizer\\|ERROR: AddressSanitizer\\|ERROR: LeakSanitizer\\|runtime error:/,/^SUMMARY/p' " + log +
             " 2>/dev/null | head -n 120")
              .out;
      if (!report.empty()) out += "--- " + name + ".log, its sanitizer report:\n" + report;
    }
    return out;
  }

  testing::ScopedTempDir tmp_{"hair-netns"};
  std::string env_, script_;
  bool made_ = false;
};

TEST_F(NetnsLan, FourStationHostsCaptureThroughTheServerHost) {
  json status;
  bool streaming = false;
  for (int i = 0; i < testing::StretchedCount(90) && !streaming; ++i) {
    status = json::parse(Ctl("status").out, nullptr, false);
    int n = 0;
    if (status.is_object() && status.value("ok", false))
      for (const auto& s : status["stations"]) n += s["state"] == "streaming";
    streaming = n == 4;
    if (!streaming) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_TRUE(streaming) << status.dump();
  for (const auto& s : status["stations"]) EXPECT_EQ(s["host"].get<std::string>().rfind("hairt", 0), 0u) << s.dump();

  Shell cap = Ctl("capture --label netns --frames 8");
  ASSERT_EQ(cap.exit_code, 0) << cap.out;
  json c = json::parse(cap.out, nullptr, false);
  ASSERT_TRUE(c.is_object()) << cap.out;
  EXPECT_FALSE(c["partial"].get<bool>()) << cap.out;
  ASSERT_EQ(c["skews"].size(), 4u);
  // A skew past the bound names the gaps between the station's frames (their server-clock times),
  // so that a camera starved of its frame rate shows apart from a sync that chose the wrong frame.
  auto manifest = ReadManifest(c["session"].get<std::string>());
  ASSERT_TRUE(manifest.ok()) << manifest.status().ToString();
  auto gaps_ms = [&](int station) {
    std::string out;
    for (const auto& st : manifest->stations)
      if (st.station_id == station)
        for (size_t k = 1; k < st.frame_server_times_ns.size(); ++k)
          out += " " + std::to_string((st.frame_server_times_ns[k] - st.frame_server_times_ns[k - 1]) / 1000000);
    return out;
  };
  for (const auto& s : c["skews"])
    EXPECT_LE(s["max_skew_ms"].get<double>(), testing::SkewBoundMs()) << s.dump() << "; frame gaps, ms:" << gaps_ms(s["station"].get<int>());
  auto v = VerifySession(c["session"].get<std::string>());
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(c["session"].get<std::string>()) / "station-4" / "dslr.jpg"));

  // The server host is reachable only over the LAN: from this (root) namespace there is no route.
  auto outside = testing::RunTool("server/tools/hairctl", "--server tcp://10.77.0.1:5771 --insecure --timeout-ms 1500 --json status");
  EXPECT_EQ(outside.exit_code, 2) << outside.out;
}

// Issue 18: one station's cable is cut. The server marks it lost, a capture meanwhile is partial
// and names it, and the station streams again and captures whole once the cable is back.
TEST_F(NetnsLan, AStationWhoseLinkIsCutIsLostThenResumes) {
  auto states = [&] {
    std::map<int, std::string> out;
    json s = json::parse(Ctl("status").out, nullptr, false);
    if (s.is_object() && s.value("ok", false))
      for (const auto& st : s["stations"]) out[st["station"].get<int>()] = st["state"].get<std::string>();
    return out;
  };
  auto wait_for = [&](int station, const std::string& state, int seconds) {
    for (int i = 0; i < testing::StretchedCount(seconds * 2); ++i) {
      if (states()[station] == state) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return false;
  };
  for (int st = 1; st <= 4; ++st) ASSERT_TRUE(wait_for(st, "streaming", 45)) << "station " << st << Logs();

  Shell cut = Sh(env_ + " bash " + script_ + " link 3 down");
  ASSERT_EQ(cut.exit_code, 0) << cut.out;
  EXPECT_TRUE(wait_for(3, "LOST", 15)) << "the server marks the cut station lost" << Logs();
  Shell partial = Ctl("capture --label cut-link --frames 4 --no-dslr");
  ASSERT_EQ(partial.exit_code, 0) << partial.out;
  json p = json::parse(partial.out, nullptr, false);
  ASSERT_TRUE(p.is_object()) << partial.out;
  EXPECT_TRUE(p["partial"].get<bool>()) << partial.out;
  auto m = ReadManifest(p["session"].get<std::string>());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_NE(m->Station(3), nullptr);
  EXPECT_FALSE(m->Station(3)->present);
  for (int st : {1, 2, 4}) {
    ASSERT_NE(m->Station(st), nullptr) << "station " << st;
    EXPECT_TRUE(m->Station(st)->present) << "station " << st;
  }

  Shell back = Sh(env_ + " bash " + script_ + " link 3 up");
  ASSERT_EQ(back.exit_code, 0) << back.out;
  EXPECT_TRUE(wait_for(3, "streaming", 45)) << "the station resumes when its link returns" << Logs();
  Shell whole = Ctl("capture --label link-back --frames 4 --no-dslr");
  ASSERT_EQ(whole.exit_code, 0) << whole.out;
  json w = json::parse(whole.out, nullptr, false);
  ASSERT_TRUE(w.is_object()) << whole.out;
  EXPECT_FALSE(w["partial"].get<bool>()) << whole.out << Logs();
}

TEST(NetnsLanScript, SaysClearlyWhenNamespacesAreUnavailable) {
  // An unprivileged user cannot make namespaces: the script must say so and exit 77 (skip).
  if (getuid() != 0 || Sh("command -v setpriv").exit_code != 0) GTEST_SKIP() << "needs root and setpriv to drop to an unprivileged user";
  Shell r = Sh("setpriv --reuid 65534 --regid 65534 --clear-groups bash " + std::string(HAIR_SOURCE_DIR) + "/deploy/netns-lan.sh check");
  EXPECT_EQ(r.exit_code, 77) << r.out;
  EXPECT_NE(r.out.find("network namespaces unavailable: needs root"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace hair
