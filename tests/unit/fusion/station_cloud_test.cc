#include "server/fusion/station_cloud.h"

#include <gtest/gtest.h>

#include "common/sim/rig.h"
#include "server/fusion/background.h"

namespace hair::fusion {
namespace {

Intrinsics Pinhole(int w, int h, double f) {
  Intrinsics k;
  k.width = w, k.height = h, k.fx = k.fy = f, k.cx = (w - 1) / 2.0, k.cy = (h - 1) / 2.0;
  return k;
}

TEST(StationCloudOptions, DefaultsAreValid) {
  EXPECT_TRUE(FlyingPixelOptions{}.Validate().ok());
  EXPECT_TRUE(OutlierOptions{}.Validate().ok());
  EXPECT_TRUE(DslrTextureOptions{}.Validate().ok());
  EXPECT_TRUE(FaceBoxOptions{}.Validate().ok());
  EXPECT_TRUE(CaptureVolumeOptions{}.Validate().ok());
}

TEST(RemoveFlyingPixels, DropsTheMixedBandAtADepthEdgeOnly) {
  // A square at 1 m in front of a wall at 2 m, with a one-pixel band of 1.5 m readings around
  // it: what a temporal mean of frames that hit either side makes.
  const Intrinsics k = Pinhole(64, 48, 60);
  DepthImage d(64, 48, 1e-3);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const bool inside = u >= 20 && u < 44 && v >= 12 && v < 36;
      const bool band = u >= 19 && u < 45 && v >= 11 && v < 37 && !inside;
      d.at(u, v) = inside ? 1000 : band ? 1500 : 2000;
    }
  OrganizedPoints p = DepthToPoints(k, d);
  const size_t dropped = RemoveFlyingPixels({}, p);
  EXPECT_EQ(dropped, size_t(26 * 26 - 24 * 24));
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const bool band = d.at(u, v) == 1500;
      EXPECT_EQ(bool(p.valid[size_t(v) * 64 + u]), !band) << u << "," << v;
    }
}

TEST(OrganizedNormals, FollowATiltedPlaneAndFaceTheCamera) {
  const Intrinsics k = Pinhole(80, 60, 80);
  // The plane n.x = 1.2 with n tilted 30 degrees about y: depth where each ray meets it.
  const Eigen::Vector3d n = Eigen::Vector3d(std::sin(M_PI / 6), 0, std::cos(M_PI / 6));
  DepthImage d(80, 60, 1e-4);
  for (int v = 0; v < 60; ++v)
    for (int u = 0; u < 80; ++u) {
      const Eigen::Vector3d ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1);
      d.at(u, v) = uint16_t(std::lround(1.2 / n.dot(ray) / 1e-4));
    }
  const OrganizedPoints p = DepthToPoints(k, d);
  const auto normals = OrganizedNormals(p, 3, {});
  double worst = 0;
  for (int v = 3; v < 57; ++v)
    for (int u = 3; u < 77; ++u) {
      const Eigen::Vector3f m = normals[size_t(v) * 80 + u];
      ASSERT_GT(m.norm(), 0.99f);
      worst = std::max(worst, std::acos(std::min(1.0, -m.cast<double>().dot(n))) * 180 / M_PI);
    }
  // 0.1 mm depth steps on a 7x7 window: well under a degree.
  EXPECT_LT(worst, 1.0);
}

TEST(ProjectDslrTexture, ColoursWhatTheDslrSeesAndNotWhatItCannot) {
  StationCalibration cal;
  cal.station_id = 3;
  cal.dslr = Pinhole(400, 300, 500);
  StationCloud c;
  c.station_id = 3;
  // Two points on one DSLR ray (the farther is hidden), one beside them, one outside the image.
  c.cloud.points = {{0.1f, 0.05f, 1.0f}, {0.15f, 0.075f, 1.5f}, {-0.1f, 0.0f, 1.2f}, {5.0f, 0.0f, 1.0f}};
  c.cloud.colors.assign(4, {1, 2, 3});
  int asked_w = 0, asked_h = 0;
  DslrRegionReader reader = [&](int x0, int y0, int w, int h) -> Result<JpegRegion> {
    asked_w = w, asked_h = h;
    JpegRegion r;
    r.x0 = x0, r.y0 = y0, r.width = w, r.height = h, r.full_width = 400, r.full_height = 300;
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) r.pixels.insert(r.pixels.end(), {uint8_t(x % 256), uint8_t(y % 256), 7});
    return r;
  };
  auto s = ProjectDslrTexture({}, cal, reader, c);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->seen, 2u);
  EXPECT_EQ(s->hidden, 1u);
  EXPECT_EQ(s->outside, 1u);
  ASSERT_EQ(c.dslr_seen, (std::vector<uint8_t>{1, 0, 1, 0}));
  // Point 0 projects to (199.5 + 50, 149.5 + 25): bilinear between columns 249 and 250.
  EXPECT_NEAR(c.dslr_colors[0][0], 249.5, 0.6);
  EXPECT_NEAR(c.dslr_colors[0][1], 174.5, 0.6);
  EXPECT_EQ(c.dslr_colors[0][2], 7);
  EXPECT_EQ(c.dslr_colors[1], (std::array<uint8_t, 3>{1, 2, 3}));  // keeps its Kinect colour
  // Only the rectangle the two visible points span was decoded, not the 400x300 image.
  EXPECT_LT(asked_w, 100);
  EXPECT_LT(asked_h, 40);
}

TEST(CalibratedCaptureVolume, CentresOnWhereTheStationsLook) {
  sim::RigOptions exact;
  exact.rotation_sigma_deg = 0, exact.translation_sigma_m = 0;
  auto ideal = sim::MakeRig(exact);
  ASSERT_TRUE(ideal.ok());
  // Unperturbed stations aim exactly at the head centre, the rig origin, from 5 cm above it.
  auto c = CalibratedCaptureVolume({}, ideal->truth);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_LT(c->centre_rig.norm(), 1e-9);
  EXPECT_GT(c->up_rig.dot(Eigen::Vector3d::UnitY()), 0.999);
  auto rig = sim::MakeRig({});
  ASSERT_TRUE(rig.ok());
  auto v = CalibratedCaptureVolume({}, rig->truth);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  // With the default 2 degree / 2 cm errors each axis misses the centre by about 4.5 cm; the
  // meeting point stays well inside a head's radius of it.
  EXPECT_LT(v->centre_rig.norm(), 0.07);
  EXPECT_GT(v->up_rig.dot(Eigen::Vector3d::UnitY()), 0.99);
  RigCalibration parallel = rig->truth;
  for (auto& s : parallel.stations) s.rig_from_station.rotation = Eigen::Quaterniond::Identity();
  auto bad = CalibratedCaptureVolume({}, parallel);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("parallel"), std::string::npos);
}

TEST(FaceBoxOptions, NamesWhatIsWrong) {
  FaceBoxOptions o;
  o.max_face_width_m = 0.05;  // below the minimum
  EXPECT_NE(o.Validate().message().find("min_face_width_m"), std::string::npos) << o.Validate().message();
  o = {};
  o.min_relief_m = -1;
  EXPECT_NE(o.Validate().message().find("min_relief_m"), std::string::npos) << o.Validate().message();
}

TEST(FindFaceBox, RejectsACascadeThatIsNotOne) {
  ColorImage rgb(64, 48);
  OrganizedPoints p;
  auto r = FindFaceBox({}, "<opencv_storage><nothing>1</nothing></opencv_storage>", rgb, p, StationCalibration{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cascade"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace hair::fusion
