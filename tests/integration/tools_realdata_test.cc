// hair-sim with the real head mesh and the real CT2Hair strands.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/integration/run_tool.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;

TEST(ToolsRealData, RealStrandsOnTheRealHead) {
  auto hair = testing::TestDataFile("hair/Bangs_100.hair");
  auto head = testing::TestDataFile("head/generic_neutral_mesh.obj");
  if (hair.empty() || head.empty()) GTEST_SKIP() << "shared data not found: set HAIR_TEST_DATA to the shared data folder";
  testing::ScopedTempDir tmp;
  auto sim = RunTool("server/tools/hair-sim", "--out " + tmp.path().string() + " --hair " + hair.string() + " --hair-scale 0.001 --head " +
                                                  head.string() + " --frames 2 --no-dslr --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  json j = json::parse(sim.out);
  EXPECT_EQ(j["strands"].get<int>(), 100);
  EXPECT_EQ(j["points"].get<int>(), 1165);
  auto v = RunTool("server/tools/hair-session", "--json verify " + j["sessions"][0]["session"].get<std::string>());
  EXPECT_EQ(v.exit_code, 0) << v.out;
}

}  // namespace
}  // namespace hair
