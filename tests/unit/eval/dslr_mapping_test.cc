#include "server/eval/dslr_mapping.h"

#include <gtest/gtest.h>

#include "common/geometry/camera.h"

namespace hair::eval {
namespace {

TEST(DslrMappingOptions, DefaultsAreValid) { EXPECT_TRUE(DslrMappingOptions{}.Validate().ok()); }

TEST(DslrMappingOptions, NegativeDepthNoiseIsRefused) {
  DslrMappingOptions o;
  o.depth_noise_per_m2 = -1e-3;
  EXPECT_FALSE(o.Validate().ok());
}

Intrinsics MakeK(int w, int h, double f) {
  Intrinsics k;
  k.width = w, k.height = h, k.fx = f, k.fy = f, k.cx = w / 2.0, k.cy = h / 2.0;
  return k;
}

RigCalibration OneStation() {
  RigCalibration rig;
  StationCalibration s;
  s.station_id = 1;
  s.depth = s.ir = MakeK(640, 480, 580);
  s.rgb = MakeK(640, 480, 525);
  s.dslr = MakeK(4752, 3168, 4200);
  s.rgb_from_depth = RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.025, 0, 0));
  s.dslr_from_rgb = RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, -0.1, 0));
  rig.stations.push_back(s);
  return rig;
}

// With the truth as the estimate and no depth noise the projective model is exact; a map that
// is off by a constant 3 px is off by exactly that. A station 2 mm off is measurably wrong.
TEST(EvaluateDslrMapping, ScoresBothModelsAgainstTheTrueProjection) {
  const RigCalibration truth = OneStation();
  std::map<std::string, std::vector<Eigen::Vector3d>> sets;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) sets["head"].emplace_back(0.02 * i, 0.02 * j, 1.0 + 0.01 * (i + j));
  const StationCalibration& s = truth.stations[0];
  std::map<int, std::function<Eigen::Vector2d(const Eigen::Vector2d&)>> maps;
  maps[1] = [&s](const Eigen::Vector2d& rgb) {
    const Eigen::Vector3d q = s.dslr_from_rgb * Deproject(s.rgb, rgb, 1.0);  // the pinhole, no distortion
    return Eigen::Vector2d(s.dslr.fx * q.x() / q.z() + s.dslr.cx + 3, s.dslr.fy * q.y() / q.z() + s.dslr.cy);
  };
  DslrMappingOptions o;
  o.depth_noise_per_m2 = 0;
  auto r = EvaluateDslrMapping(o, truth, truth, maps, sets);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  const DslrMappingError& e = (*r)[0];
  EXPECT_EQ(e.projective.points, 121);
  EXPECT_LT(e.projective.rms_px, 1e-6);
  EXPECT_GT(e.piecewise_linear.median_px, 3.0 - 1e-6);  // 3 px along x, and parallax along y off the 1 m plane
  RigCalibration off = truth;
  off.stations[0].dslr_from_rgb.translation.x() += 0.002;
  r = EvaluateDslrMapping(o, off, truth, maps, sets);
  ASSERT_TRUE(r.ok());
  EXPECT_GT((*r)[0].projective.median_px, 5.0);  // 2 mm at 1 m through f = 4200 px: 8.4 px
  EXPECT_FALSE(EvaluateDslrMapping(o, truth, truth, {}, sets).ok());
}

}  // namespace
}  // namespace hair::eval
