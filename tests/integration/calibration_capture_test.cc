// Calibration captures through the capture network: simulated stations in a changing world
// (hairsim://...&world=FILE), `hair-sim --world FILE --place-board K` moving the board as a person
// would, and `hairctl capture --calibration` saving depth, RGB, IR and DSLR views of it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "common/io/session_store.h"
#include "tests/integration/child_process.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::ChildProcess;
using testing::RunTool;
namespace fs = std::filesystem;

bool BoardIn(const fs::path& image, double scale) {
  cv::Mat g = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
  if (g.empty()) return false;
  if (scale != 1) cv::resize(g, g, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  return cv::findChessboardCorners(g, cv::Size(9, 6), corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
}

TEST(CalibrationCapture, TheBoardMovesAndEveryStationThatSeesItSavesItsViews) {
  testing::ScopedTempDir tmp("hair-calcap");
  const std::string world = (tmp.path() / "world.json").string();
  const std::string plan = " --pair-poses 1 --intrinsic-poses 0";
  auto place = RunTool("server/tools/hair-sim", "--world " + world + " --place-board 0 --json" + plan);
  ASSERT_EQ(place.exit_code, 0) << place.out;
  json placed = json::parse(place.out);
  EXPECT_EQ(placed["placed_for_stations"], json::array({1, 2})) << place.out;

  int base = hair::testing::FreeTcpPorts(2);
  const std::string stations = "tcp://127.0.0.1:" + std::to_string(base), operators = "tcp://127.0.0.1:" + std::to_string(base + 1);
  ChildProcess server(testing::BuiltTool("server/tools/hair-server").string(),
                      {"--insecure", "--stations", stations, "--operators", operators, "--sessions", (tmp.path() / "sessions").string(),
                       "--capture-timeout-ms", testing::StretchedMsArg(40000), "--trigger-margin-ms", testing::StretchedMsArg(300)},
                      (tmp.path() / "server.log").string());
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (int s : {1, 2})
    nodes.push_back(
        std::make_unique<ChildProcess>(testing::BuiltTool("node/hair-node").string(),
                                       std::vector<std::string>{"--insecure", "--station", std::to_string(s), "--server", stations, "--camera",
                                                                "hairsim://station/" + std::to_string(s) + "?strands=200&world=" + world},
                                       (tmp.path() / ("node" + std::to_string(s) + ".log")).string()));
  auto ctl = [&](const std::string& args) {
    auto r = RunTool("server/tools/hairctl", "--insecure --timeout-ms " + testing::StretchedMsArg(3000) + " --server " + operators + " --json " + args);
    return json::parse(r.out, nullptr, false);
  };
  bool up = false;
  for (int i = 0; i < testing::StretchedCount(120) && !up; ++i) {
    json s = ctl("status");
    int n = 0;
    if (s.is_object() && s.value("ok", false))
      for (const auto& st : s["stations"]) n += st["state"] == "streaming";
    up = n == 2;
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_TRUE(up) << server.Log();
  // Captures until the stations show the world as it is (a station that still renders the last
  // world refuses, and says so).
  auto capture = [&](const std::string& args) {
    json c;
    for (int attempt = 0; attempt < 10; ++attempt) {
      c = ctl("capture " + args);
      if (c.is_object() && c.value("ok", false) && !c["partial"].get<bool>()) return c;
      if (c.is_object() && c.contains("skews"))
        for (const auto& s : c["skews"])
          if (!s["present"].get<bool>()) {
            EXPECT_NE(s["error"].get<std::string>().find("still shows generation"), std::string::npos) << c.dump();
          }
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    return c;
  };

  json cal = capture("--calibration --label calib-pair-1-2-00 --frames 4");
  ASSERT_FALSE(cal["partial"].get<bool>()) << cal.dump() << nodes[0]->Log();
  const fs::path session = cal["session"].get<std::string>();
  auto m = ReadManifest(session);
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->IsCalibration());
  auto v = VerifySession(session);
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  for (const char* st : {"station-1", "station-2"}) {
    EXPECT_TRUE(BoardIn(session / st / "ir.png", 1)) << st << ": no chessboard in the IR image";
    EXPECT_TRUE(BoardIn(session / st / "kinect_rgb.png", 1)) << st << ": no chessboard in the Kinect RGB image";
    EXPECT_TRUE(BoardIn(session / st / "dslr.jpg", 0.25)) << st << ": no chessboard in the DSLR still";
  }

  // The board goes away and the head of hair comes back: a hair capture shows no board and no IR.
  ASSERT_EQ(RunTool("server/tools/hair-sim", "--world " + world + " --place-board -1" + plan).exit_code, 0);
  json hair = capture("--label hair-after --frames 4 --no-dslr");
  ASSERT_FALSE(hair["partial"].get<bool>()) << hair.dump();
  const fs::path hs = hair["session"].get<std::string>();
  EXPECT_FALSE(fs::exists(hs / "station-1" / "ir.png"));
  EXPECT_FALSE(BoardIn(hs / "station-1" / "kinect_rgb.png", 1));
}

}  // namespace
}  // namespace hair
