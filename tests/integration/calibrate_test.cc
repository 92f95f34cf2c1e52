// hair-calibrate on simulated calibration sessions (hair-sim --calibration), against the truth.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "common/codec/image_codec.h"
#include "common/core/rigid_transform.h"
#include "common/geometry/camera.h"
#include "common/geometry/depth.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "tests/integration/child_process.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::RunTool;
namespace fs = std::filesystem;

class Calibrate : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = new testing::ScopedTempDir("hair-calibrate");
    auto r = RunTool("server/tools/hair-sim",
                     "--out " + dir_->path().string() + " --calibration --pair-poses 4 --intrinsic-poses 6 --no-dslr --no-contact-sheet --json");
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
    json r = Calibrate::Run("intrinsics --images " + Calibrate::Sessions(std::string("*/station-1/") + cam + ".png") + " --board 9x6 --square 0.04",
                            &code);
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
                              Calibrate::Sessions("*-calib-pair-1-2-*/station-2/kinect_rgb.png") + " --left-intrinsics-images " +
                              Calibrate::Sessions("*/station-1/kinect_rgb.png") + " --right-intrinsics-images " +
                              Calibrate::Sessions("*/station-2/kinect_rgb.png") + " --board 9x6 --square 0.04",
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

// Worst station pose error of a rig file against the truth, with station 1 aligned.
PoseError WorstStation(const RigCalibration& est, const RigCalibration& truth) {
  const RigidTransform align = truth.Station(1)->rig_from_station * est.Station(1)->rig_from_station.Inverse();
  PoseError worst;
  for (const auto& s : est.stations) {
    PoseError e = ComparePoses(align * s.rig_from_station, truth.Station(s.station_id)->rig_from_station);
    worst.rotation_deg = std::max(worst.rotation_deg, e.rotation_deg);
    worst.translation_m = std::max(worst.translation_m, e.translation_m);
  }
  return worst;
}

void TheWholeRigChainsAroundTheRingAndReportsItsLoop() {
  const std::string out = (Calibrate::dir_->path() / "rig.yaml").string();
  const std::string methods = (Calibrate::dir_->path() / "methods").string();
  int code = 0;
  json r = Calibrate::Run("rig --sessions " + (Calibrate::dir_->path() / "sessions").string() + " --out " + out + " --methods-out " + methods, &code);
  ASSERT_EQ(code, 0) << r.dump();
  auto est = ReadRigCalibration(out);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  ASSERT_EQ(est->stations.size(), 4u);
  for (const auto& s : est->stations) {
    PoseError d = ComparePoses(s.rgb_from_depth, Calibrate::truth_->Station(s.station_id)->rgb_from_depth);
    EXPECT_LT(d.rotation_deg, 0.2) << "station " << s.station_id;
    EXPECT_LT(d.translation_m, 0.002) << "station " << s.station_id;
  }
  // The refined network against each pairwise method chained on its own.
  const PoseError refined = WorstStation(*est, *Calibrate::truth_);
  std::printf(
      "rig refined: worst station %.3f deg, %.2f mm; loop closure after refinement %.3f deg, %.2f mm, before (pairwise PnP) %.3f deg, %.2f mm\n",
      refined.rotation_deg, refined.translation_m * 1e3, est->loop_closure_rotation_deg, est->loop_closure_translation_mm,
      est->residuals.at("loop_closure_pairwise_rotation_deg"), est->residuals.at("loop_closure_pairwise_translation_mm"));
  EXPECT_LT(refined.rotation_deg, 0.2);
  EXPECT_LT(refined.translation_m, 0.002);
  EXPECT_LT(est->loop_closure_rotation_deg, 0.3);
  EXPECT_LT(est->loop_closure_translation_mm, 3.0);
  EXPECT_GT(est->loop_closure_translation_mm, 0.0);  // measured, not assumed
  for (const char* m : {"plane", "correspondence", "pnp"}) {
    auto rig = ReadRigCalibration(methods + "/rig-" + m + ".yaml");
    ASSERT_TRUE(rig.ok()) << m << ": " << rig.status().ToString();
    const PoseError e = WorstStation(*rig, *Calibrate::truth_);
    std::printf("method %-14s chained: worst station %.3f deg, %.2f mm; loop %.3f deg, %.2f mm\n", m, e.rotation_deg, e.translation_m * 1e3,
                rig->loop_closure_rotation_deg, rig->loop_closure_translation_mm);
    EXPECT_LT(e.rotation_deg, 1.0) << m;
    EXPECT_LT(e.translation_m, 0.015) << m;
    EXPECT_GT(e.rotation_deg, refined.rotation_deg) << m << ": the refinement should beat every pairwise chain";
  }
  // The IR-to-depth offset from the depth readings on tilted boards, starting from none at all.
  const std::string from_zero = (Calibrate::dir_->path() / "rig-offset-from-zero.yaml").string();
  json z =
      Calibrate::Run("rig --sessions " + (Calibrate::dir_->path() / "sessions").string() + " --out " + from_zero + " --ir-offset-start 0 0", &code);
  ASSERT_EQ(code, 0) << z.dump();
  auto zero = ReadRigCalibration(from_zero);
  ASSERT_TRUE(zero.ok());
  for (const auto& s : zero->stations) {
    const double e = (s.ir_to_depth_offset_px - Calibrate::truth_->Station(s.station_id)->ir_to_depth_offset_px).norm();
    std::printf("station %d IR-to-depth offset %.3f, %.3f px from a start of 0, 0 (truth %.1f, %.1f)\n", s.station_id, s.ir_to_depth_offset_px.x(),
                s.ir_to_depth_offset_px.y(), Calibrate::truth_->Station(s.station_id)->ir_to_depth_offset_px.x(),
                Calibrate::truth_->Station(s.station_id)->ir_to_depth_offset_px.y());
    EXPECT_LT(e, 0.5) << "station " << s.station_id;
  }
  // No DSLR images in these sessions: the report and the file say the DSLR is not calibrated.
  bool said = false;
  for (const auto& c : r["cameras"]) said |= c["camera"] == "dslr" && c["note"].get<std::string>().find("NOT CALIBRATED") != std::string::npos;
  EXPECT_TRUE(said) << r.dump();
  EXPECT_EQ(est->residuals.at("station_1_dslr_calibrated"), 0.0);
  ASSERT_EQ(r["pairs"].size(), 4u);
  for (const auto& p : r["pairs"]) {
    EXPECT_GE(p["boards_seen_by_both"].get<int>(), 3) << p.dump();
    EXPECT_GE(p["boards_lifted"].get<int>(), 3) << p.dump();
  }
}

// hairctl calibrate: the same sessions calibrated by a real hair-server as a job, followed to
// the end, the rig file in the server's calibration store; then the mistakes an operator makes.
void CalibrateAsAServerJob() {
  const fs::path store = Calibrate::dir_->path() / "sessions";
  int base = hair::testing::FreeTcpPorts(2);
  const std::string operators = "tcp://127.0.0.1:" + std::to_string(base + 1);
  testing::ChildProcess server(
      testing::BuiltTool("server/tools/hair-server").string(),
      {"--insecure", "--stations", "tcp://127.0.0.1:" + std::to_string(base), "--operators", operators, "--sessions", store.string()},
      (Calibrate::dir_->path() / "server.log").string());
  auto ctl = [&](const std::string& args) {
    return RunTool("server/tools/hairctl", "--insecure --timeout-ms " + testing::StretchedMsArg(10000) + " --server " + operators + " --json " + args);
  };
  std::string names;
  for (const auto& e : fs::directory_iterator(store)) names += " " + e.path().filename().string();
  auto r = ctl("calibrate --name job-rig" + names);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::set<std::string> stages;
  std::string final_json;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("{\"event\"", 0) == 0)
      stages.insert(json::parse(line)["stage"].get<std::string>().substr(0, 18));
    else
      final_json += line + "\n";
  }
  EXPECT_GE(stages.size(), 3u) << r.out;  // the board search and the calibration's steps
  json done = json::parse(final_json, nullptr, false);
  ASSERT_FALSE(done.is_discarded()) << r.out;
  EXPECT_EQ(done["state"], "succeeded") << r.out;
  EXPECT_EQ(done["result"], fs::absolute(Calibrate::dir_->path() / "calibrations" / "job-rig.yaml").string());
  auto rig = ReadRigCalibration(done["result"].get<std::string>());
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  const PoseError e = WorstStation(*rig, *Calibrate::truth_);
  std::printf("hairctl calibrate (server job): worst station %.3f deg, %.2f mm; %zu progress stages\n", e.rotation_deg, e.translation_m * 1e3,
              stages.size());
  EXPECT_LT(e.rotation_deg, 0.2);
  EXPECT_LT(e.translation_m, 0.002);
  // The mistakes: a session not in the store, a path, a name already taken.
  auto missing = ctl("calibrate no-such-session");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.out.find("not in the store"), std::string::npos) << missing.out;
  auto path = ctl("calibrate ../sessions");
  EXPECT_NE(path.out.find("not a path"), std::string::npos) << path.out;
  auto taken = ctl("calibrate --name job-rig" + names);
  EXPECT_NE(taken.out.find("already exists"), std::string::npos) << taken.out;
  // A job cancelled while it searches the images ends cancelled, and writes nothing.
  auto started = ctl("calibrate --no-wait --name cancelled-rig" + names);
  ASSERT_EQ(started.exit_code, 0) << started.out;
  const std::string id = json::parse(started.out)["job_id"];
  ctl("cancel " + id);  // answers with the state at that moment; the loop below waits for the end
  json c;
  for (int i = 0; i < testing::StretchedCount(100); ++i) {
    c = json::parse(ctl("job " + id).out, nullptr, false);
    if (c.value("state", "") != "running" && c.value("state", "") != "queued") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(c.value("state", ""), "cancelled") << c.dump();
  EXPECT_FALSE(fs::exists(Calibrate::dir_->path() / "calibrations" / "cancelled-rig.yaml"));
}

// The registration function (3.1)-(3.6) with the calibrated rig: along every image row that
// crosses a pair board's left or right edge, the depth edge (the outer boundary of the last
// reading on the board: a foreground surface reads up to its edge, while the holes of a Kinect
// fall on the background side, in the projector's shadow) is carried into the Kinect RGB image
// and compared with the colour edge there (where the grey crosses halfway from the backdrop to
// the board's white border, to a tenth of a pixel).
std::vector<double> EdgeGaps(const RigCalibration* est, std::vector<double>* signed_gaps) {
  std::vector<double> gaps;
  for (const auto& e : fs::directory_iterator(Calibrate::dir_->path() / "sessions")) {
    const std::string name = e.path().filename().string();
    const size_t at = name.find("calib-pair-");  // pair boards: the board's edges stand against the backdrop
    if (at == std::string::npos) continue;
    for (int id : {name[at + 11] - '0', name[at + 13] - '0'}) {
      const StationCalibration& sc = *est->Station(id);  // NOLINT
      const fs::path sd = e.path() / ("station-" + std::to_string(id));
      auto depth = DecodeDepthPng(*ReadFileBytes(sd / "depth.png"), kSessionDepthUnitM);
      int w = 0, h = 0;
      auto grey = DecodeGray(*ReadFileBytes(sd / "kinect_rgb.png"), &w, &h);
      if (!depth.ok() || !grey.ok()) return {};
      auto g = [&](double x, int y) {
        const int x0 = int(std::floor(x));
        const double f = x - x0;
        return (1 - f) * (*grey)[size_t(y * w + x0)] + f * (*grey)[size_t(y * w + x0 + 1)];
      };
      for (int v = 0; v < depth->height; ++v) {
        int last = -1;
        for (int u = 0; u < depth->width; ++u) {
          if (!depth->at(u, v)) continue;
          if (last >= 0 && u - last <= 6) {
            const double za = depth->at(last, v) * kSessionDepthUnitM, zb = depth->at(u, v) * kSessionDepthUnitM;
            if (std::abs(za - zb) > 0.15) {
              // The board is the nearer side; the edge is midway between the two readings.
              const double z = std::min(za, zb);
              const Eigen::Vector3d p = Deproject(sc.depth, Eigen::Vector2d(za < zb ? last + 0.5 : u - 0.5, v), z);
              auto c = DepthPointToColorPixel(sc.rgb, sc.rgb_from_depth, p);
              if (c && c->x() > 12 && c->x() < w - 13 && c->y() >= 0 && c->y() < h) {
                const int y = int(std::lround(c->y()));
                // The backdrop's and the white border's grey, a few pixels either side.
                const bool board_left = za < zb;
                const double board_g = g(c->x() + (board_left ? -5 : 5), y), back_g = g(c->x() + (board_left ? 5 : -5), y);
                if (board_g > back_g + 40) {
                  const double half = 0.5 * (board_g + back_g);
                  double best = 1e9;
                  for (double x = c->x() - 8; x <= c->x() + 8; x += 0.1)
                    if ((g(x, y) - half) * (g(x + 0.1, y) - half) <= 0 && std::abs(x + 0.05 - c->x()) < std::abs(best)) best = x + 0.05 - c->x();
                  if (best < 1e8) gaps.push_back(std::abs(best)), signed_gaps->push_back(board_left ? best : -best);  // + outwards
                }
              }
            }
          }
          last = u;
        }
      }
    }
  }
  return gaps;
}

void RegisteredColourEdgesMeetDepthEdges() {
  auto est = ReadRigCalibration(Calibrate::dir_->path() / "rig.yaml");
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  double means[2] = {0, 0};
  for (const RigCalibration* rig : {&*est, Calibrate::truth_}) {
    std::vector<double> sg;
    std::vector<double> gaps = EdgeGaps(rig, &sg);
    ASSERT_GT(gaps.size(), 200u);
    std::sort(gaps.begin(), gaps.end());
    double mean = 0, bias = 0;
    for (double d : gaps) mean += d / double(gaps.size());
    for (double d : sg) bias += d / double(sg.size());
    std::printf(
        "%s: registered colour edges against depth edges over %zu board-edge rows: mean %.2f px, median %.2f px, p90 %.2f px, signed mean %.2f px\n",
        rig == Calibrate::truth_ ? "true rig" : "calibrated rig", gaps.size(), mean, gaps[gaps.size() / 2], gaps[gaps.size() * 9 / 10], bias);
    means[rig == Calibrate::truth_] = mean;
    if (rig != Calibrate::truth_) {
      EXPECT_LT(mean, 1.0);
      EXPECT_LT(gaps[gaps.size() * 9 / 10], 1.0);
    }
  }
  EXPECT_LT(std::abs(means[0] - means[1]), 0.2) << "the calibrated registration should do as well as the true one";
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
  {
    SCOPED_TRACE("registration");
    RegisteredColourEdgesMeetDepthEdges();
  }
  {
    SCOPED_TRACE("server job");
    CalibrateAsAServerJob();
  }
}

}  // namespace
}  // namespace hair

namespace hair {
namespace {

// With DSLR stills: the DSLR's reprojection after refinement, and the thesis's piecewise-linear
// map against the projective model on the true head and hair of a hair session of the same rig.
TEST(CalibrateWithDslr, ProjectiveDslrModelBeatsThePiecewiseLinearMapOffTheBoard) {
  testing::ScopedTempDir dir("hair-calibrate-dslr");
  // The 16 calibration sessions' DSLR stills are input data here: under a sanitizer they come from
  // the plain build's hair-sim (FixtureSimTool).
  auto sim = RunTool(testing::FixtureSimTool().string(),
                     "--out " + dir.path().string() + " --calibration --pair-poses 3 --intrinsic-poses 1 --seed 3 --no-contact-sheet --json");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  auto hair =
      RunTool("server/tools/hair-sim", "--out " + (dir.path() / "hair").string() + " --no-dslr --strands 400 --seed 3 --no-contact-sheet --json");
  ASSERT_EQ(hair.exit_code, 0) << hair.out;
  const std::string rig = (dir.path() / "rig.yaml").string();
  auto r = RunTool("server/tools/hair-calibrate", "--json rig --sessions " + (dir.path() / "sessions").string() + " --out " + rig);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  auto est = ReadRigCalibration(rig);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  for (int id = 1; id <= 4; ++id) {
    const double rms = est->residuals.at("refined_station_" + std::to_string(id) + "_dslr_rms_px");
    std::printf("station %d DSLR reprojection RMS after refinement %.3f px\n", id, rms);
    EXPECT_LT(rms, 0.5);
    EXPECT_EQ(est->residuals.count("station_" + std::to_string(id) + "_dslr_calibrated"), 0u);
  }
  fs::path truth_dir;
  for (const auto& e : fs::directory_iterator(dir.path() / "hair" / "truth"))
    if (e.is_directory()) truth_dir = e.path();
  ASSERT_FALSE(truth_dir.empty());
  auto m = RunTool("server/tools/hair-eval",
                   "--json dslr-map --sessions " + (dir.path() / "sessions").string() + " --estimate " + rig + " --truth " + truth_dir.string());
  ASSERT_EQ(m.exit_code, 0) << m.out;
  json j = json::parse(m.out);
  ASSERT_EQ(j["stations"].size(), 8u) << m.out;  // 4 stations x {head, hair}
  for (const auto& s : j["stations"]) {
    const double pl = s["piecewise_linear"]["median_px"], pr = s["projective"]["median_px"];
    std::printf("station %d %s: piecewise-linear median %.2f px, projective %.2f px over %d points\n", s["station"].get<int>(),
                s["points"].get<std::string>().c_str(), pl, pr, s["projective"]["points"].get<int>());
    EXPECT_GT(s["projective"]["points"].get<int>(), 100);
    EXPECT_LT(pr, 2.0);
    EXPECT_LT(pr, pl);
  }
}

}  // namespace
}  // namespace hair
