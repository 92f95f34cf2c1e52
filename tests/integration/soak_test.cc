// A short soak: deploy/soak.sh runs hair-server and four hair-node daemons (simulated stations)
// for a minute with a capture every 10 s, and samples their resident memory after each. Every
// capture completes whole, memory does not grow after the warm-up, and the frames each station
// dropped are reported. The ten-minute run is the same script (deploy/soak.sh --minutes 10).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "tests/integration/run_tool.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;

TEST(Soak, OneMinuteOfCapturesEveryTenSecondsCompletesWithoutMemoryGrowth) {
  testing::ScopedTempDir tmp("hair-soak-test");
  const std::string summary = (tmp.path() / "soak.json").string();
  // Under a sanitizer the stations stream at SimFps() and the script's waits stretch by the time
  // scale (tests/support/test_time.h); at full speed that is the 30 fps of a Kinect.
  const std::string cmd = "HAIR_BUILD=" + std::string(HAIR_BINARY_DIR) + " HAIR_SOAK_DIR=" + (tmp.path() / "run").string() +
                          " HAIR_SOAK_CAMERA_QUERY='strands=300&" + testing::SimFpsQuery() + "'" +
                          " HAIR_TEST_TIME_SCALE=" + std::to_string(std::max(1L, std::lround(testing::TestTimeScale()))) + " bash " +
                          std::string(HAIR_SOURCE_DIR) + "/deploy/soak.sh --minutes 1 --interval-s 10 --warmup-s 20 --json " + summary + " 2>&1";
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int status = pclose(p);
  std::printf("%s", out.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  std::ifstream in(summary);
  json s = json::parse(in, nullptr, false);
  ASSERT_TRUE(s.is_object()) << "no summary from deploy/soak.sh:\n" << out;

  EXPECT_EQ(s["captures"], 6);
  EXPECT_EQ(s["completed"], s["captures"]) << out;
  ASSERT_EQ(s["frames_dropped"].size(), 4u);
  for (const auto& d : s["frames_dropped"]) EXPECT_GE(d.get<int>(), 0) << "every station reports its dropped frames: " << out;
  // After the warm-up (the ring buffers full, the first sessions written) a process keeps its
  // size: 16 MB is a tenth of a node's ring of 90 frames and well above the allocator's noise.
  for (const auto& [name, g] : s["growth"].items()) {
    EXPECT_GT(g["at_warmup_kb"].get<double>(), 0) << name << " was not running at the warm-up sample";
    EXPECT_LT(g["growth_kb"].get<double>(), 16 * 1024) << name << " grew after the warm-up:\n" << out;
  }
}

}  // namespace
}  // namespace hair
