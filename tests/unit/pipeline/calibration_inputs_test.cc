// The calibration stages' inputs from disk (server/pipeline/calibration_inputs.h): which folders
// are calibration sessions, the board views and depth patches read from them, and the input
// errors a person can act on.
#include "server/pipeline/calibration_inputs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <mutex>

#include "common/io/session_store.h"
#include "tests/unit/pipeline/sim_sessions.h"

namespace hair::pipeline {
namespace {

namespace fs = std::filesystem;

class CalibrationInputs : public testing::SimSessionsTest {
 protected:
  testing::ScopedTempDir scratch_{"hair-calib-inputs"};
};

TEST_F(CalibrationInputs, PicksTheCalibrationSessionsOutOfAFolderOfSessions) {
  ASSERT_FALSE(Hair().empty());
  ASSERT_FALSE(Calibration().empty());
  auto from_root = CalibrationSessions({sessions_->Root().string()});
  ASSERT_TRUE(from_root.ok()) << from_root.status().ToString();
  EXPECT_EQ(*from_root, std::vector<fs::path>{Calibration()});
  // A session folder is taken as it is.
  auto direct = CalibrationSessions({Calibration().string()});
  ASSERT_TRUE(direct.ok()) << direct.status().ToString();
  EXPECT_EQ(*direct, std::vector<fs::path>{Calibration()});
}

TEST_F(CalibrationInputs, AFolderWithoutACalibrationSessionIsNamed) {
  auto empty = CalibrationSessions({scratch_.path().string()});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kNotFound);
  EXPECT_NE(empty.status().message().find(scratch_.path().string()), std::string::npos) << empty.status().message();
  EXPECT_NE(empty.status().message().find("neither a session"), std::string::npos) << empty.status().message();

  const fs::path only_hair = scratch_.path() / "hair-only";
  testing::CopySession(Hair(), only_hair);
  auto none = CalibrationSessions({only_hair.string()});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("1 sessions and no calibration session"), std::string::npos) << none.status().message();
}

TEST_F(CalibrationInputs, ReadsTheBoardInEveryStationsImagesAndTheDepthAroundIt) {
  std::vector<std::pair<size_t, size_t>> progress;
  std::mutex m;
  auto obs = LoadRigObservations({Calibration()}, calib::BoardSpec{}, 2, [&](size_t done, size_t total) {
    std::lock_guard<std::mutex> lock(m);
    progress.emplace_back(done, total);
    return true;
  });
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  const std::string name = Calibration().filename().string();
  ASSERT_EQ(obs->sessions.size(), 1u);
  EXPECT_EQ(fs::path(obs->sessions[0]), fs::absolute(Calibration()));
  // Four stations with an IR and a Kinect RGB image each (no DSLR still in this session).
  ASSERT_EQ(progress.size(), 8u);
  EXPECT_EQ(std::max_element(progress.begin(), progress.end())->first, 8u);
  for (const auto& p : progress) EXPECT_EQ(p.second, 8u);
  for (int id = 1; id <= 4; ++id) {
    ASSERT_TRUE(obs->views.count(id)) << "station " << id;
    EXPECT_EQ(obs->views.at(id).at("ir").size(), 1u);
    EXPECT_EQ(obs->views.at(id).at("kinect_rgb").size(), 1u);
    EXPECT_FALSE(obs->views.at(id).count("dslr"));
    // device.json's factory DSLR intrinsics stand in for the missing DSLR views.
    ASSERT_TRUE(obs->factory_dslr.count(id)) << "station " << id;
    EXPECT_EQ(obs->factory_dslr.at(id).width, 4752);
  }
  // The board was placed for stations 1 and 2: both cameras of each find all 54 corners, and the
  // depth patch cut around the IR corners holds them and readings of the board.
  for (int id : {1, 2}) {
    for (const char* camera : {"ir", "kinect_rgb"}) {
      const calib::BoardView& v = obs->views.at(id).at(camera)[0];
      EXPECT_TRUE(v.found) << "station " << id << " " << camera << ": " << v.problem;
      EXPECT_EQ(v.corners.size(), 54u);
      EXPECT_EQ(v.name, name);
    }
    ASSERT_TRUE(obs->depth.count(id) && obs->depth.at(id).count(name)) << "station " << id;
    const calib::DepthPatch& p = obs->depth.at(id).at(name);
    EXPECT_EQ(p.unit_m, kSessionDepthUnitM);
    ASSERT_EQ(p.data.size(), size_t(p.width) * size_t(p.height));
    for (const auto& c : obs->views.at(id).at("ir")[0].corners) {
      EXPECT_GE(c.x(), p.x0);
      EXPECT_LT(c.x(), p.x0 + p.width);
      EXPECT_GE(c.y(), p.y0);
      EXPECT_LT(c.y(), p.y0 + p.height);
    }
    EXPECT_GT(std::count_if(p.data.begin(), p.data.end(), [](uint16_t d) { return d != 0; }), long(p.data.size() / 2));
  }
}

TEST_F(CalibrationInputs, AProgressCallbackThatSaysStopCancels) {
  auto obs = LoadRigObservations({Calibration()}, calib::BoardSpec{}, 1, [](size_t, size_t) { return false; });
  ASSERT_FALSE(obs.ok());
  EXPECT_EQ(obs.status().code(), StatusCode::kCancelled);
}

TEST_F(CalibrationInputs, AHairSessionIsRefusedByName) {
  auto obs = LoadRigObservations({Calibration(), Hair()}, calib::BoardSpec{}, 2);
  ASSERT_FALSE(obs.ok());
  EXPECT_EQ(obs.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(obs.status().message().find(Hair().string()), std::string::npos) << obs.status().message();
  EXPECT_NE(obs.status().message().find("is a hair session, not a calibration session"), std::string::npos) << obs.status().message();
}

TEST_F(CalibrationInputs, ACorruptDepthPngNamesTheSessionStationAndFile) {
  const fs::path copy = testing::CopySession(Calibration(), scratch_.path());
  testing::Corrupt(copy / "station-1" / "depth.png");
  auto obs = LoadRigObservations({copy}, calib::BoardSpec{}, 2);
  ASSERT_FALSE(obs.ok());
  const std::string& m = obs.status().message();
  EXPECT_NE(m.find("station 1"), std::string::npos) << m;
  EXPECT_NE(m.find((copy / "station-1" / "depth.png").string()), std::string::npos) << m;
}

TEST_F(CalibrationInputs, AMissingStationFolderIsNamed) {
  const fs::path copy = testing::CopySession(Calibration(), scratch_.path());
  fs::remove_all(copy / "station-2");
  auto obs = LoadRigObservations({copy}, calib::BoardSpec{}, 2);
  ASSERT_FALSE(obs.ok());
  EXPECT_EQ(obs.status().code(), StatusCode::kNotFound);
  EXPECT_NE(obs.status().message().find((copy / "station-2").string()), std::string::npos) << obs.status().message();
}

TEST_F(CalibrationInputs, AFileThatIsNoImageIsAViewWithItsProblem) {
  const fs::path missing = scratch_.path() / "no-such.png";
  calib::BoardView v = DetectBoardInFile(missing.string(), calib::BoardSpec{});
  EXPECT_FALSE(v.found);
  EXPECT_EQ(v.name, missing.string());
  EXPECT_NE(v.problem.find(missing.string()), std::string::npos) << v.problem;
  const fs::path junk = scratch_.path() / "junk.png";
  testing::Corrupt(junk);
  v = DetectBoardInFile(junk.string(), calib::BoardSpec{});
  EXPECT_FALSE(v.found);
  EXPECT_NE(v.problem.find("not a readable image"), std::string::npos) << v.problem;
  // The IR image of a station the board was placed for has it.
  v = DetectBoardInFile((Calibration() / "station-1" / "ir.png").string(), calib::BoardSpec{});
  EXPECT_TRUE(v.found) << v.problem;
}

}  // namespace
}  // namespace hair::pipeline
