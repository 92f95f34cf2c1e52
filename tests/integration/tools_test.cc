// hair-sim, hair-session and hair-eval as a user runs them: real processes, files on disk, JSON out.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/integration/run_tool.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;

TEST(Tools, SimulateVerifyAndScoreAHairSession) {
  testing::ScopedTempDir tmp;
  auto sim = RunTool("server/tools/hair-sim", "--out " + tmp.path().string() + " --strands 400 --style curly --frames 2 --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  json j = json::parse(sim.out);
  ASSERT_TRUE(j["ok"].get<bool>());
  ASSERT_EQ(j["sessions"].size(), 1u);
  std::string session = j["sessions"][0]["session"];
  std::string truth = j["sessions"][0]["truth"];
  EXPECT_EQ(j["strands"].get<int>(), 400);
  EXPECT_TRUE(std::filesystem::exists(j["contact_sheet"].get<std::string>()));

  auto v = RunTool("server/tools/hair-session", "--json verify " + session);
  ASSERT_EQ(v.exit_code, 0) << v.out;
  EXPECT_TRUE(json::parse(v.out)["ok"].get<bool>());

  auto e = RunTool("server/tools/hair-eval", "--json strands --estimate " + truth + "/strands.hair --truth " + truth + "/strands.hair");
  ASSERT_EQ(e.exit_code, 0) << e.out;
  json ej = json::parse(e.out);
  ASSERT_EQ(ej["scores"].size(), 3u);
  for (const auto& s : ej["scores"]) EXPECT_DOUBLE_EQ(s["f1"].get<double>(), 1.0);

  auto rig = RunTool("server/tools/hair-eval",
                     "--json calibration --estimate " + tmp.path().string() + "/truth/rig.yaml --truth " + tmp.path().string() + "/truth/rig.yaml");
  ASSERT_EQ(rig.exit_code, 0) << rig.out;
  EXPECT_LT(json::parse(rig.out)["max_rotation_error_deg"].get<double>(), 1e-6);

  // Corrupt one byte of one file: verify fails and names it.
  {
    std::fstream f(session + "/station-2/depth.png", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    f.put('\x7f');
  }
  auto bad = RunTool("server/tools/hair-session", "--json verify " + session);
  EXPECT_EQ(bad.exit_code, 1);
  json bj = json::parse(bad.out);
  ASSERT_EQ(bj["problems"].size(), 1u);
  EXPECT_EQ(bj["problems"][0]["path"], "station-2/depth.png");

  auto list = RunTool("server/tools/hair-session", "--json list " + tmp.path().string() + "/sessions");
  ASSERT_EQ(list.exit_code, 0);
  EXPECT_EQ(json::parse(list.out)["sessions"].size(), 1u);
}

TEST(Tools, CalibrationSessionsCarryTheBoardAndTheIrImage) {
  testing::ScopedTempDir tmp;
  auto sim = RunTool("server/tools/hair-sim",
                     "--out " + tmp.path().string() + " --calibration --pair-poses 1 --intrinsic-poses 1 --frames 1 --no-dslr --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  json j = json::parse(sim.out);
  ASSERT_EQ(j["sessions"].size(), 8u);  // 4 pairs + 4 single stations
  std::string session = j["sessions"][0]["session"];
  EXPECT_NE(session.find("calib-pair-1-2-00"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(session + "/station-1/ir.png"));
  std::ifstream scene(j["sessions"][0]["truth"].get<std::string>() + "/scene.json");
  json sj = json::parse(scene);
  EXPECT_EQ(sj["board"]["corners_in_rig"].size(), 54u);
  EXPECT_EQ(sj["placed_for_stations"], json({1, 2}));
}

TEST(Tools, BadInputGivesAClearErrorAndNoOutput) {
  testing::ScopedTempDir tmp;
  auto style = RunTool("server/tools/hair-sim", "--out " + tmp.path().string() + " --style spiky");
  EXPECT_NE(style.exit_code, 0);
  std::ofstream(tmp.path() / "broken.hair") << "HAIR but far too short";
  auto hair = RunTool("server/tools/hair-sim", "--out " + tmp.path().string() + "/o --hair " + (tmp.path() / "broken.hair").string() + " --json");
  EXPECT_EQ(hair.exit_code, 1);
  json j = json::parse(hair.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_NE(j["error"].get<std::string>().find("broken.hair"), std::string::npos) << j.dump();
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "o" / "sessions"));
  auto verify = RunTool("server/tools/hair-session", "--json verify " + tmp.path().string());
  EXPECT_EQ(verify.exit_code, 2);
  EXPECT_NE(json::parse(verify.out)["error"].get<std::string>().find("manifest.json"), std::string::npos);
}

}  // namespace
}  // namespace hair
