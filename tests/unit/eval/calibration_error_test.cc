#include "server/eval/calibration_error.h"

#include <gtest/gtest.h>

namespace hair::eval {
namespace {

RigCalibration Rig() {
  RigCalibration r;
  for (int i = 1; i <= 4; ++i) {
    StationCalibration s;
    s.station_id = i;
    s.rgb = {640, 480, 525, 525, 319.5, 239.5, {}};
    double th = (i - 1) * M_PI / 2;
    s.rig_from_station = RigidTransform(Eigen::Matrix3d(Eigen::AngleAxisd(th + M_PI, Eigen::Vector3d::UnitY())),
                                        Eigen::Vector3d(1.2 * std::sin(th), 0, 1.2 * std::cos(th)));
    r.stations.push_back(s);
  }
  return r;
}

TEST(CalibrationError, DefaultsAreValid) { EXPECT_TRUE(CalibrationErrorOptions{}.Validate().ok()); }

TEST(CalibrationError, AFrameChangeIsNoErrorAndAPerturbationIsReported) {
  RigCalibration truth = Rig();
  // The estimate lives in station 1's frame: every pose left-multiplied by the same transform.
  RigCalibration est = truth;
  RigidTransform s1_from_rig = truth.stations[0].rig_from_station.Inverse();
  for (auto& s : est.stations) s.rig_from_station = s1_from_rig * s.rig_from_station;
  auto r = CompareCalibration({}, est, truth);
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->max_rotation_deg, 1e-6);
  EXPECT_LT(r->max_translation_mm, 1e-6);

  // Station 3 off by 0.5 degrees about its own axis and 2 mm along x.
  RigidTransform delta(Eigen::Matrix3d(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0.002, 0, 0));
  est.stations[2].rig_from_station = est.stations[2].rig_from_station * delta;
  est.stations[3].rgb.fx += 1.5;
  r = CompareCalibration({}, est, truth);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->stations[2].rotation_deg, 0.5, 1e-6);
  EXPECT_NEAR(r->stations[2].translation_mm, 2.0, 1e-6);
  EXPECT_NEAR(r->stations[1].rotation_deg, 0.0, 1e-6);
  EXPECT_NEAR(r->stations[3].rgb_focal_error_px, 1.5, 1e-9);
  EXPECT_NEAR(r->max_rotation_deg, 0.5, 1e-6);
}

TEST(CalibrationError, MissingStationsAreNamed) {
  RigCalibration truth = Rig(), est = Rig();
  est.stations.pop_back();
  auto r = CompareCalibration({}, est, truth);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->missing_stations, std::vector<int>{4});
  CalibrationErrorOptions o;
  o.reference_station = 4;
  EXPECT_FALSE(CompareCalibration(o, est, truth).ok());
}

}  // namespace
}  // namespace hair::eval
