// CalibrateRig (server/calib/rig) on board corners projected exactly through a known two-station
// rig: what is an error, what is a summary termination, and that it recovers the rig.
#include "server/calib/rig.h"

#include <gtest/gtest.h>

#include <random>

#include "common/core/units.h"
#include "common/geometry/camera.h"

namespace hair::calib {
namespace {

TEST(RigCalibrationOptions, DefaultsAreValid) { EXPECT_TRUE(RigCalibrationOptions{}.Validate().ok()); }

TEST(RigCalibrationOptions, AnInvalidBoardOrIntrinsicsOptionIsRefused) {
  RigCalibrationOptions o;
  o.board.cols = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.intrinsics.min_views = 1;
  EXPECT_FALSE(o.Validate().ok());
}

Intrinsics MakeK(double f) {
  Intrinsics k;
  k.width = 640, k.height = 480, k.fx = f, k.fy = f, k.cx = 322, k.cy = 238;
  return k;
}

// Two stations 0.4 m apart, both looking along +z and turned 10 degrees towards each other;
// twelve boards 0.9-1.1 m ahead that both see, each turned differently. Corners are the exact
// projections, plus Gaussian noise of `noise_px`.
struct TwoStations {
  std::vector<StationCalibration> truth;
  RigObservations obs;
};

TwoStations MakeTwoStations(double noise_px) {
  TwoStations t;
  for (int s = 0; s < 2; ++s) {
    StationCalibration sc;
    sc.station_id = s + 1;
    const double side = s == 0 ? -1 : 1;
    sc.rig_from_station =
        RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(DegToRad(-10 * side), Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.2 * side, 0, 0));
    sc.ir = MakeK(580);
    sc.rgb = MakeK(525);
    sc.rgb_from_depth = RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.025, 0, 0));
    t.truth.push_back(sc);
  }
  // Station 1 is the rig frame: the truth as CalibrateRig states it.
  const RigidTransform first_from_rig = t.truth[0].rig_from_station.Inverse();
  for (auto& sc : t.truth) sc.rig_from_station = first_from_rig * sc.rig_from_station;
  BoardSpec board;
  const std::vector<Eigen::Vector3d> object = board.ObjectPoints();
  const Eigen::Vector3d centre(0.5 * (board.cols - 1) * board.square_m, 0.5 * (board.rows - 1) * board.square_m, 0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, noise_px);
  for (int b = 0; b < 12; ++b) {
    const std::string name = "session-" + std::to_string(b);
    t.obs.sessions.push_back(name);
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(DegToRad(-30 + 5.0 * b), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(DegToRad(b % 2 ? 20 : -20), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const RigidTransform rig_from_board(r, Eigen::Vector3d(0.03 * (b % 3 - 1), 0.02 * (b % 2), 0.9 + 0.02 * b) - r * centre);
    for (const auto& sc : t.truth) {
      for (const char* cam : {"ir", "kinect_rgb"}) {
        const bool ir = std::string(cam) == "ir";
        const Intrinsics& k = ir ? sc.ir : sc.rgb;
        const RigidTransform cam_from_board = (ir ? RigidTransform() : sc.rgb_from_depth) * sc.rig_from_station.Inverse() * rig_from_board;
        BoardView v;
        v.name = name, v.width = k.width, v.height = k.height, v.found = true;
        for (const auto& p : object) {
          auto px = Project(k, cam_from_board * p);
          EXPECT_TRUE(px && px->x() > 10 && px->y() > 10 && px->x() < k.width - 10 && px->y() < k.height - 10) << name << " leaves the image";
          v.corners.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
        }
        t.obs.views[sc.station_id][cam].push_back(v);
      }
    }
  }
  return t;
}

TEST(CalibrateRig, NoSessionsOrOneStationAreErrors) {
  RigObservations none;
  auto r = CalibrateRig({}, none);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);

  TwoStations t = MakeTwoStations(0);
  t.obs.views.erase(2);
  r = CalibrateRig({}, t.obs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("1 station(s)"), std::string::npos) << r.status().message();
}

TEST(CalibrateRig, ACancelledProgressIsACancelledError) {
  RigCalibrationOptions o;
  o.progress = [](const std::string&) { return false; };
  auto r = CalibrateRig(o, MakeTwoStations(0).obs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

TEST(CalibrateRig, TooFewViewsIsAFailedTerminationNamingTheCamera) {
  TwoStations t = MakeTwoStations(0);
  auto& ir = t.obs.views[1]["ir"];
  for (size_t i = 2; i < ir.size(); ++i) ir[i].found = false, ir[i].problem = "covered";
  auto r = CalibrateRig({}, t.obs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->report.termination, Termination::kFailed);
  EXPECT_NE(r->report.message.find("station 1 IR camera: only 2 usable board views of 12"), std::string::npos) << r->report.message;
  EXPECT_NE(r->report.BriefReport().find("failed"), std::string::npos) << r->report.BriefReport();
}

// With the Kinect's factory intrinsics known (device.json), a camera that saw too few boards keeps
// them, the rig still calibrates, and the report says which camera was NOT CALIBRATED.
TEST(CalibrateRig, TooFewViewsWithFactoryIntrinsicsKeepsThemAndSaysSo) {
  TwoStations t = MakeTwoStations(0);
  auto& ir = t.obs.views[1]["ir"];
  for (size_t i = 2; i < ir.size(); ++i) ir[i].found = false, ir[i].problem = "covered";
  Intrinsics depth = t.truth[0].ir;  // the depth camera: the IR camera moved by the IR-to-depth offset
  depth.cx -= 5, depth.cy -= 4;
  depth.fx *= 1.01;  // a factory value, 1 % off the truth
  t.obs.factory_depth[1] = depth;
  t.obs.factory_rgb[1] = t.truth[0].rgb;
  auto r = CalibrateRig({}, t.obs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->report.converged()) << r->report.BriefReport();
  EXPECT_NEAR(r->rig.stations[0].ir.fx, depth.fx, 1e-9);
  EXPECT_NEAR(r->rig.stations[0].ir.cx, t.truth[0].ir.cx, 1e-9);  // the offset undone
  EXPECT_EQ(r->rig.residuals.at("station_1_ir_calibrated"), 0);
  EXPECT_NE(r->report.BriefReport().find("NOT CALIBRATED: the factory intrinsics stand in"), std::string::npos) << r->report.BriefReport();
  RigCalibrationOptions strict;
  strict.factory_intrinsics_fallback = false;
  auto s = CalibrateRig(strict, t.obs);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->report.termination, Termination::kFailed);
}

// Without refinement the result is the PnP chain; exact corners give the truth to well under a
// millimetre and a hundredth of a degree (a wrong frame or a swapped transform is centimetres off).
TEST(CalibrateRig, ExactCornersGiveTheTrueRigAndNoWallClock) {
  TwoStations t = MakeTwoStations(0);
  RigCalibrationOptions o;
  o.refine = false;
  auto r = CalibrateRig(o, t.obs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->report.converged()) << r->report.BriefReport();
  ASSERT_EQ(r->rig.stations.size(), 2u);
  const PoseError e = ComparePoses(r->rig.stations[1].rig_from_station, t.truth[1].rig_from_station);
  EXPECT_LT(e.rotation_deg, 0.01);
  EXPECT_LT(e.translation_m, 2e-4);
  EXPECT_NEAR(r->rig.stations[0].rgb.fx, 525, 0.5);
  EXPECT_NEAR(r->rig.stations[1].ir.fx, 580, 0.5);
  EXPECT_TRUE(r->rig.created_utc.empty());  // the caller stamps it
  EXPECT_GT(r->report.time_s, 0);
  EXPECT_EQ(r->rig.sessions.size(), 12u);
}

// One Ceres iteration cannot meet the refinement's tolerances on noisy corners: no convergence is
// the report's termination, with the refinement named, not an error.
TEST(CalibrateRig, ARefinementThatDoesNotConvergeIsATerminationNotAnError) {
  TwoStations t = MakeTwoStations(0.3);
  RigCalibrationOptions o;
  o.network.max_iterations = 1;
  o.network.use_depth = false;
  auto r = CalibrateRig(o, t.obs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->report.termination, Termination::kNoConvergence) << r->report.BriefReport();
  EXPECT_NE(r->report.message.find("network refinement"), std::string::npos) << r->report.message;

  o.network.max_iterations = 200;
  r = CalibrateRig(o, t.obs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->report.converged()) << r->report.BriefReport();
  // Converged, the corners fit to their noise: 0.3 px per axis is 0.42 px RMS per corner.
  for (const char* k : {"refined_station_1_kinect_rgb_rms_px", "refined_station_2_ir_rms_px"}) {
    ASSERT_TRUE(r->rig.residuals.count(k)) << k;
    EXPECT_LT(r->rig.residuals.at(k), 0.5) << k;
    EXPECT_GT(r->rig.residuals.at(k), 0.2) << k;
  }
}

}  // namespace
}  // namespace hair::calib
