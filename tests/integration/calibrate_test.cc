// hair-calibrate on simulated calibration sessions (hair-sim --calibration), against the truth.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>

#include "common/core/rigid_transform.h"
#include "common/io/rig_calibration.h"
#include "tests/integration/run_tool.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;
namespace fs = std::filesystem;

class Calibrate : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = new testing::ScopedTempDir("hair-calibrate");
    auto r = RunTool("server/tools/hair-sim", "--out " + dir_->path().string() +
                                                  " --calibration --pair-poses 4 --intrinsic-poses 4 --no-dslr --no-contact-sheet --json");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    auto truth = ReadRigCalibration(dir_->path() / "truth" / "rig.yaml");
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    truth_ = new RigCalibration(*truth);
  }
  static void TearDownTestSuite() {
    delete truth_;
    delete dir_;
  }
  static std::string Sessions(const std::string& pattern) { return "'" + (dir_->path() / "sessions" / pattern).string() + "'"; }
  static json Run(const std::string& args, int* code = nullptr) {
    auto r = RunTool("server/tools/hair-calibrate", "--json " + args);
    if (code) *code = r.exit_code;
    return json::parse(r.out, nullptr, false);
  }
  static inline testing::ScopedTempDir* dir_ = nullptr;
  static inline RigCalibration* truth_ = nullptr;
};

void IntrinsicsOfTheKinectRgbAndIrCamerasMatchTheTruth() {
  for (const char* cam : {"kinect_rgb", "ir"}) {
    int code = 0;
    json r = Calibrate::Run("intrinsics --images " + Calibrate::Sessions(std::string("*/station-1/") + cam + ".png") + " --board 9x6 --square 0.04", &code);
    ASSERT_EQ(code, 0) << r.dump();
    const Intrinsics& t = std::string(cam) == "ir" ? Calibrate::truth_->Station(1)->ir : Calibrate::truth_->Station(1)->rgb;
    const json& k = r["intrinsics"];
    std::printf("%s: fx %.3f (truth %.3f) fy %.3f (%.3f) cx %.3f (%.3f) cy %.3f (%.3f), RMS %.4f px\n", cam, k["fx"].get<double>(), t.fx,
                k["fy"].get<double>(), t.fy, k["cx"].get<double>(), t.cx, k["cy"].get<double>(), t.cy, r["rms_px"].get<double>());
    EXPECT_NEAR(k["fx"].get<double>(), t.fx, 0.005 * t.fx) << cam;
    EXPECT_NEAR(k["fy"].get<double>(), t.fy, 0.005 * t.fy) << cam;
    EXPECT_NEAR(k["cx"].get<double>(), t.cx, 3.0) << cam;
    EXPECT_NEAR(k["cy"].get<double>(), t.cy, 3.0) << cam;
    EXPECT_LT(r["rms_px"].get<double>(), 0.5) << cam;
    // Station 1 sees the board only in its own and its neighbours' placements: the rest are named.
    int dropped = 0;
    for (const auto& v : r["views"])
      if (!v["used"].get<bool>()) {
        ++dropped;
        EXPECT_FALSE(v["dropped_because"].get<std::string>().empty()) << v.dump();
      }
    EXPECT_GT(dropped, 0);
  }
}

void StereoBetweenAdjacentStationsMatchesTheTruth() {
  int code = 0;
  // Each camera's intrinsics from all its views; the extrinsic from the boards both saw.
  json r = Calibrate::Run("stereo --left " + Calibrate::Sessions("*-calib-pair-1-2-*/station-1/kinect_rgb.png") + " --right " +
                   Calibrate::Sessions("*-calib-pair-1-2-*/station-2/kinect_rgb.png") + " --left-intrinsics-images " + Calibrate::Sessions("*/station-1/kinect_rgb.png") +
                   " --right-intrinsics-images " + Calibrate::Sessions("*/station-2/kinect_rgb.png") + " --board 9x6 --square 0.04",
               &code);
  ASSERT_EQ(code, 0) << r.dump();
  const StationCalibration& s1 = *Calibrate::truth_->Station(1);
  const StationCalibration& s2 = *Calibrate::truth_->Station(2);
  // rgb2_from_rgb1 through the rig frame (a station's frame is its depth camera's).
  RigidTransform truth = s2.rgb_from_depth * s2.rig_from_station.Inverse() * s1.rig_from_station * s1.rgb_from_depth.Inverse();
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r["R"][size_t(i)][size_t(j)];
  RigidTransform est(R, Eigen::Vector3d(r["T_m"][0], r["T_m"][1], r["T_m"][2]));
  PoseError e = ComparePoses(est, truth);
  std::printf("stereo 1-2 from %d pairs: rotation error %.3f deg, translation error %.2f mm, RMS %.4f px\n", r["pairs"].get<int>(), e.rotation_deg,
              e.translation_m * 1e3, r["rms_px"].get<double>());
  EXPECT_LT(e.rotation_deg, 0.5);
  EXPECT_LT(e.translation_m, 0.02);
}

void ImagesWithoutABoardAreAnErrorThatNamesThem() {
  int code = 0;
  // Station 3 sees no board in the 1-2 placements.
  json r = Calibrate::Run("intrinsics --images " + Calibrate::Sessions("*-calib-pair-1-2-*/station-3/kinect_rgb.png"), &code);
  EXPECT_EQ(code, 1);
  const std::string why = r.value("error", "");
  EXPECT_NE(why.find("usable board views"), std::string::npos) << why;
  EXPECT_NE(why.find("no 9x6 chessboard found"), std::string::npos) << why;
  EXPECT_NE(why.find("station-3/kinect_rgb.png"), std::string::npos) << why;
  json none = Calibrate::Run("intrinsics --images '/nonexistent/*.png'", &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(none.value("error", "").find("matches no file"), std::string::npos) << none.dump();
  json square = Calibrate::Run("intrinsics --images " + Calibrate::Sessions("*/station-1/ir.png") + " --board 7x7", &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(square.value("error", "").find("ambiguous"), std::string::npos) << square.dump();
}

void TheWholeRigChainsAroundTheRingAndReportsItsLoop() {
  const std::string out = (Calibrate::dir_->path() / "rig.yaml").string();
  int code = 0;
  json r = Calibrate::Run("rig --sessions " + (Calibrate::dir_->path() / "sessions").string() + " --out " + out, &code);
  ASSERT_EQ(code, 0) << r.dump();
  auto est = ReadRigCalibration(out);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  ASSERT_EQ(est->stations.size(), 4u);
  // Station 1 is the rig frame; each station's pose against the truth, with station 1 aligned.
  const RigidTransform align = Calibrate::truth_->Station(1)->rig_from_station * est->Station(1)->rig_from_station.Inverse();
  double worst_rot = 0, worst_mm = 0;
  for (const auto& s : est->stations) {
    PoseError e = ComparePoses(align * s.rig_from_station, Calibrate::truth_->Station(s.station_id)->rig_from_station);
    worst_rot = std::max(worst_rot, e.rotation_deg);
    worst_mm = std::max(worst_mm, e.translation_m * 1e3);
    PoseError d = ComparePoses(s.rgb_from_depth, Calibrate::truth_->Station(s.station_id)->rgb_from_depth);
    EXPECT_LT(d.rotation_deg, 0.6) << "station " << s.station_id;
    EXPECT_LT(d.translation_m, 0.008) << "station " << s.station_id;
  }
  std::printf("rig from pairwise stereo: worst station rotation error %.3f deg, translation %.2f mm; loop closure %.3f deg, %.2f mm\n", worst_rot,
              worst_mm, est->loop_closure_rotation_deg, est->loop_closure_translation_mm);
  EXPECT_LT(worst_rot, 0.6);
  EXPECT_LT(worst_mm, 10.0);
  EXPECT_GT(est->loop_closure_translation_mm, 0.0);  // measured, not assumed
  // No DSLR images in these sessions: the report and the file say the DSLR is not calibrated.
  bool said = false;
  for (const auto& c : r["cameras"]) said |= c["camera"] == "dslr" && c["note"].get<std::string>().find("NOT CALIBRATED") != std::string::npos;
  EXPECT_TRUE(said) << r.dump();
  EXPECT_EQ(est->residuals.at("station_1_dslr_calibrated"), 0.0);
  ASSERT_EQ(r["pairs"].size(), 4u);
  for (const auto& p : r["pairs"]) EXPECT_GE(p["boards_seen_by_both"].get<int>(), 3) << p.dump();
}

// One test, so that the sessions are rendered once (ctest runs each gtest case in its own process).
TEST_F(Calibrate, OnSimulatedSessions) {
  {
    SCOPED_TRACE("intrinsics");
    IntrinsicsOfTheKinectRgbAndIrCamerasMatchTheTruth();
  }
  {
    SCOPED_TRACE("stereo");
    StereoBetweenAdjacentStationsMatchesTheTruth();
  }
  {
    SCOPED_TRACE("rig");
    TheWholeRigChainsAroundTheRingAndReportsItsLoop();
  }
  {
    SCOPED_TRACE("errors");
    ImagesWithoutABoardAreAnErrorThatNamesThem();
  }
}

}  // namespace
}  // namespace hair
