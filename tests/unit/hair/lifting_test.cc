#include "server/hair/lifting.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "common/geometry/camera.h"

namespace hair::strands {
namespace {

// A station 1.2 m in front of the rig origin on +Z, looking back at it (station frame: OpenCV
// axes, so its y and z are the rig's -y and -z), the DSLR 10 cm above the Kinect and turned a
// little, both with distortion.
StationCalibration TestStation() {
  StationCalibration s;
  s.station_id = 1;
  s.depth = {640, 480, 575, 575, 319.5, 239.5, {0, 0, 0, 0, 0}};
  s.rgb = {640, 480, 520, 520, 319.5, 239.5, {0.04, -0.09, 0, 0, 0}};
  s.dslr = {4752, 3168, 4270, 4265, 2375.5, 1583.5, {-0.06, 0.03, 0, 0, 0}};
  s.rgb_from_depth = RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.025, 0, 0));
  s.dslr_from_rgb = RigidTransform(Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d(0, 0.11, 0.01));
  Eigen::Matrix3d r = Eigen::Vector3d(1, -1, -1).asDiagonal();
  s.rig_from_station = RigidTransform(r, Eigen::Vector3d(0, 0, 1.2));
  return s;
}

// Points of the plane rig z = z_rig, on a grid of `step_m` over the x and y ranges.
std::vector<Eigen::Vector3f> PlanePoints(double z_rig, double x0, double x1, double y0, double y1, double step_m) {
  std::vector<Eigen::Vector3f> out;
  for (double y = y0; y <= y1 + 1e-9; y += step_m)
    for (double x = x0; x <= x1 + 1e-9; x += step_m) out.emplace_back(float(x), float(y), float(z_rig));
  return out;
}

// The DSLR pixel of a rig point.
Eigen::Vector2d PixelOf(const StationCalibration& s, const Eigen::Vector3d& p_rig) {
  const RigidTransform dslr_from_rig = s.dslr_from_rgb * s.rgb_from_depth * s.rig_from_station.Inverse();
  return *Project(s.dslr, dslr_from_rig * p_rig);
}

// Where a DSLR pixel's ray meets the plane rig z = z_rig.
Eigen::Vector3d RayOnPlane(const StationCalibration& s, const Eigen::Vector2d& px, double z_rig) {
  const RigidTransform rig_from_dslr = (s.dslr_from_rgb * s.rgb_from_depth * s.rig_from_station.Inverse()).Inverse();
  const Eigen::Vector3d o = rig_from_dslr.translation, d = rig_from_dslr.rotation * PixelRay(s.dslr, px);
  return o + d * ((z_rig - o.z()) / d.z());
}

Strand2d StrandThrough(const StationCalibration& s, const std::vector<Eigen::Vector3d>& rig_points) {
  Strand2d st;
  for (const auto& p : rig_points) st.points.push_back(PixelOf(s, p));
  return st;
}

Eigen::Vector3d P(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

TEST(LiftingTest, DefaultsAreValid) {
  EXPECT_TRUE(DslrPointMapOptions().Validate().ok());
  EXPECT_TRUE(HairPointsOptions().Validate().ok());
  EXPECT_TRUE(LiftOptions().Validate().ok());
}

TEST(LiftingTest, ValidateNamesTheBadField) {
  DslrPointMapOptions m;
  m.cell_px = 0;
  EXPECT_NE(m.Validate().message().find("cell_px"), std::string::npos);
  LiftOptions o;
  o.ring_step_px = 0;
  EXPECT_NE(o.Validate().message().find("ring_step_px"), std::string::npos);
  o = LiftOptions();
  o.sample_step_px = 0.1;
  EXPECT_FALSE(o.Validate().ok());
  o = LiftOptions();
  o.min_points = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = LiftOptions();
  o.map.visibility_tolerance_m = 0;
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_EQ(ParseDslrMapping("thesis640").value(), DslrMapping::kThesis640);
  EXPECT_FALSE(ParseDslrMapping("delaunay").ok());
}

// 2 mm points on a plane 1.2 m away, as a Kinect sees it: a pixel lifts onto its own ray where
// that meets the plane, well inside a millimetre (the plane fit is exact on a flat cloud; the
// tolerance covers float storage of the points).
TEST(LiftingTest, PixelLiftsToTheSurfaceOnItsRay) {
  const StationCalibration s = TestStation();
  const auto cloud = PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002);
  LiftOptions o;
  o.sample_step_px = 0;
  o.min_points = 1;
  for (const Eigen::Vector2d& px : {PixelOf(s, {0.0013, 0.0017, 0}), PixelOf(s, {-0.05, 0.04, 0}), PixelOf(s, {0.07, -0.08, 0})}) {
    Result<LiftResult> r = LiftStrands(o, s, cloud, {Strand2d{{px}}});
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_EQ(r->strands.size(), 1u);
    EXPECT_EQ(r->fallback[0][0], 0);
    EXPECT_LT((P(r->strands[0].points[0]) - RayOnPlane(s, px, 0.0)).norm(), 2e-4);
  }
  // The thesis's 640x480 mapping lifts to a cloud point itself: within one 2 mm spacing (its
  // cell may hold none, and a lone pixel then needs the reference-free nearby search).
  o.map.mapping = DslrMapping::kThesis640;
  o.fallback_without_reference = true;
  const Eigen::Vector2d px = PixelOf(s, {0.0013, 0.0017, 0});
  Result<LiftResult> r = LiftStrands(o, s, cloud, {Strand2d{{px}}});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  const Eigen::Vector3d q = P(r->strands[0].points[0]);
  EXPECT_LT((q - RayOnPlane(s, px, 0.0)).norm(), 0.002 * 1.5);
  bool is_cloud_point = false;
  for (const auto& c : cloud) is_cloud_point |= (c.cast<double>() - q).norm() < 1e-6;
  EXPECT_TRUE(is_cloud_point);
}

// A hole 12 mm across (about 50 DSLR px) has no depth: its centre lifts by the nearby search
// onto the plane around it.
TEST(LiftingTest, HoleIsFilledFromTheSurfaceAround) {
  const StationCalibration s = TestStation();
  std::vector<Eigen::Vector3f> cloud;
  for (const auto& p : PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002))
    if (p.head<2>().norm() > 0.006) cloud.push_back(p);
  LiftOptions o;
  o.sample_step_px = 0;
  o.min_points = 1;
  o.fallback_without_reference = true;  // one pixel: no strand around it to take a depth from
  o.fallback_radius_px = 40;            // the hole's centre is 6 mm (about 21 px) from its edge
  const Eigen::Vector2d px = PixelOf(s, {0, 0, 0});
  Result<LiftResult> r = LiftStrands(o, s, cloud, {Strand2d{{px}}});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->fallback[0][0], 1);
  EXPECT_EQ(r->summary.lifted_fallback, 1u);
  EXPECT_LT((P(r->strands[0].points[0]) - RayOnPlane(s, px, 0.0)).norm(), 5e-4);
  // Without the nearby search it has no surface.
  o.fallback_radius_px = 0;
  r = LiftStrands(o, s, cloud, {Strand2d{{px}}});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->strands.empty());
  EXPECT_EQ(r->summary.dropped_no_surface, 1u);
  EXPECT_EQ(r->summary.strands_lost, 1u);
}

// The front plane (1.0 m from the station) ends at x = 0; the background (1.5 m) starts 85 px to
// the right in the DSLR; between them nothing read. A strand running off the front plane into
// that gap lifts its gap samples onto the front plane while it is within reach, and never onto
// the background, though the background is the nearer surface in the image for the last samples.
TEST(LiftingTest, FallbackDoesNotJumpToTheBackground) {
  const StationCalibration s = TestStation();
  auto cloud = PlanePoints(0.2, -0.1, 0.0, -0.1, 0.1, 0.002);
  const auto back = PlanePoints(-0.3, 0.03, 0.3, -0.1, 0.1, 0.003);
  cloud.insert(cloud.end(), back.begin(), back.end());
  const double front_edge_u = PixelOf(s, {0, 0, 0.2}).x(), back_edge_u = PixelOf(s, {0.03, 0, -0.3}).x();
  ASSERT_GT(back_edge_u - front_edge_u, 70);
  Strand2d st;
  for (double u = front_edge_u - 200; u < back_edge_u - 20; u += 10) st.points.push_back({u, PixelOf(s, {0, 0, 0.2}).y()});
  LiftOptions o;
  o.min_points = 1;
  o.fallback_radius_px = 40;  // the thesis's wider search, which reaches the background
  Result<LiftResult> r = LiftStrands(o, s, cloud, {st});
  ASSERT_TRUE(r.ok());
  ASSERT_GE(r->strands.size(), 1u);
  size_t fallback = 0;
  for (size_t k = 0; k < r->strands.size(); ++k)
    for (size_t i = 0; i < r->strands[k].points.size(); ++i) {
      EXPECT_NEAR(r->strands[k].points[i][2], 0.2, 0.003) << "piece " << k << " point " << i;
      fallback += r->fallback[k][i];
    }
  EXPECT_GT(fallback, 5u);
  EXPECT_GT(r->summary.dropped_no_surface, 0u);  // the samples near the background found no front surface

  // A lone pixel next to the background edge, with no strand around it: by default it has no
  // reference and is dropped; allowed to, it takes the front-most surface within the radius,
  // not the nearer background.
  {
    LiftOptions d;
    d.sample_step_px = 0;
    d.min_points = 1;
    d.fallback_radius_px = 110;
    Result<LiftResult> none = LiftStrands(d, s, cloud, {Strand2d{{Eigen::Vector2d(back_edge_u - 20, PixelOf(s, {0, 0, 0.2}).y())}}});
    ASSERT_TRUE(none.ok());
    EXPECT_TRUE(none->strands.empty());
  }
  o.sample_step_px = 0;
  o.fallback_without_reference = true;
  o.fallback_radius_px = 110;  // the front edge lies 100 px away, the background 20
  const Eigen::Vector2d lone(back_edge_u - 20, PixelOf(s, {0, 0, 0.2}).y());
  r = LiftStrands(o, s, cloud, {Strand2d{{lone}}});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 1u);
  EXPECT_EQ(r->fallback[0][0], 1);
  EXPECT_NEAR(r->strands[0].points[0][2], 0.2, 0.003);
}

// A strip 30 mm wide (about 110 px) with no depth across a strand: too wide to fill or bridge,
// it splits the strand into two pieces of the same 2D strand.
TEST(LiftingTest, StrandOverAWideHoleSplits) {
  const StationCalibration s = TestStation();
  std::vector<Eigen::Vector3f> cloud;
  for (const auto& p : PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002))
    if (std::abs(p.x()) > 0.015) cloud.push_back(p);
  const Strand2d st = StrandThrough(s, {{-0.06, 0.01, 0}, {0.06, -0.01, 0}});
  LiftOptions o;
  Result<LiftResult> r = LiftStrands(o, s, cloud, {st});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->strands.size(), 2u);
  EXPECT_EQ(r->source_strand[0], 0);
  EXPECT_EQ(r->source_strand[1], 0);
  EXPECT_EQ(r->summary.strands_split, 1u);
  EXPECT_EQ(r->summary.strands_3d, 2u);
  // Each side's nearby search reaches fallback_radius_px (12 px, 3.5 mm) into the strip; its middle stays empty.
  EXPECT_LT(r->strands[0].points.back()[0], -0.003);
  EXPECT_GT(r->strands[1].points.front()[0], 0.003);
  EXPECT_LT(r->source_index[0].back(), r->source_index[1].front());
  // A narrow hole (4 mm, under the 20 px gap allowance once the nearby search has filled its
  // edges) is filled, not split.
  cloud.clear();
  for (const auto& p : PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002))
    if (std::abs(p.x()) > 0.002) cloud.push_back(p);
  r = LiftStrands(o, s, cloud, {st});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->strands.size(), 1u);
}

// Table 4's counts: 2D strands and points in, 3D strands and points out; resampling every 3 px.
TEST(LiftingTest, Table4Counts) {
  const StationCalibration s = TestStation();
  const auto cloud = PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002);
  std::vector<Strand2d> strands = {StrandThrough(s, {{-0.05, 0.05, 0}, {-0.04, 0.0, 0}, {-0.05, -0.05, 0}}),
                                   StrandThrough(s, {{0.05, 0.05, 0}, {0.05, -0.05, 0}}),
                                   StrandThrough(s, {{0.5, 0.5, 0}, {0.6, 0.5, 0}})};  // off the image's cloud
  LiftOptions o;
  Result<LiftResult> r = LiftStrands(o, s, cloud, strands);
  ASSERT_TRUE(r.ok());
  const LiftSummary& t = r->summary;
  EXPECT_EQ(t.strands_2d, 3u);
  EXPECT_EQ(t.points_2d, 7u);
  EXPECT_EQ(t.strands_3d, 2u);
  EXPECT_EQ(t.strands_lost, 1u);
  size_t points = 0;
  for (const auto& st : r->strands) points += st.points.size();
  EXPECT_EQ(t.points_3d, points);
  EXPECT_EQ(t.lifted_direct + t.lifted_fallback, points);
  EXPECT_EQ(t.samples_2d, t.lifted_direct + t.lifted_fallback + t.dropped_no_surface);
  // The second strand is 0.1 m (about 355 px) long: one sample every 3 px.
  EXPECT_NEAR(double(r->strands[1].points.size()), 355.0 / 3, 6);
  EXPECT_EQ(t.termination, Termination::kConverged);
}

// Table 3's counts: hair pixels of the mask, the cloud's visible points in it; a plane hidden
// 5 cm behind the front one projects into the mask too but is not visible.
TEST(LiftingTest, Table3CountsOnlyVisibleHairPoints) {
  const StationCalibration s = TestStation();
  auto cloud = PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002);
  const size_t front = cloud.size();
  const auto hidden = PlanePoints(-0.05, -0.05, 0.05, -0.05, 0.05, 0.002);
  cloud.insert(cloud.end(), hidden.begin(), hidden.end());
  // Hair: the left half of the DSLR image, as a quarter-resolution mask.
  Mask mask(1188, 792, 0);
  for (int y = 0; y < mask.height; ++y)
    for (int x = 0; x < mask.width / 2; ++x) mask.at(x, y) = 255;
  Result<HairPointsResult> r = ExtractHairPoints(HairPointsOptions(), s, cloud, mask);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const HairPointsSummary& t = r->summary;
  EXPECT_EQ(t.cloud_points, cloud.size());
  EXPECT_EQ(t.hair_pixels, size_t(594) * 792);
  EXPECT_EQ(t.hair_cells_640, size_t(320) * 480);
  size_t expected = 0;
  for (size_t i = 0; i < front; ++i) expected += PixelOf(s, cloud[i].cast<double>()).x() < 4752 / 2.0 - 0.5 ? 1 : 0;
  EXPECT_NEAR(double(t.hair_points), double(expected), 0.002 * double(expected));  // points on the mask's edge round either way
  EXPECT_EQ(t.visible_points, front);
  for (uint32_t i : r->indices) EXPECT_LT(i, front);
  EXPECT_GT(t.hair_cells_640_with_point, 0u);
  EXPECT_LE(t.hair_cells_640_with_point, t.hair_cells_640);
  // A mask of another aspect is an error that says what it expected.
  Result<HairPointsResult> bad = ExtractHairPoints(HairPointsOptions(), s, cloud, Mask(1000, 1000, 255));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("aspect"), std::string::npos);
}

TEST(LiftingTest, ThinCloudKeepsOneIn) {
  const auto cloud = PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002);
  EXPECT_EQ(ThinCloud(cloud, 1).size(), cloud.size());
  EXPECT_EQ(ThinCloud(cloud, 2).size(), (cloud.size() + 1) / 2);
  EXPECT_EQ(ThinCloud(cloud, 3).size(), (cloud.size() + 2) / 3);
  EXPECT_EQ(ThinCloud(cloud, 4)[1], cloud[4]);
}

// Table 6 on a plane: the thinned clouds still lift every sample (the splat radius follows the
// spacing), with more of them by the nearby search as the cloud thins.
TEST(LiftingTest, ThinnedCloudsStillLift) {
  const StationCalibration s = TestStation();
  const auto cloud = PlanePoints(0.0, -0.1, 0.1, -0.1, 0.1, 0.002);
  const Strand2d st = StrandThrough(s, {{-0.05, 0.03, 0}, {0.05, -0.03, 0}});
  LiftOptions o;
  for (int k = 1; k <= 4; ++k) {
    Result<LiftResult> r = LiftStrands(o, s, ThinCloud(cloud, k), {st});
    ASSERT_TRUE(r.ok());
    ASSERT_EQ(r->strands.size(), 1u) << "1/" << k;
    EXPECT_EQ(r->summary.dropped_no_surface, 0u);
    for (const auto& p : r->strands[0].points) EXPECT_NEAR(p[2], 0.0, 5e-4);
  }
}

// Kinect-like depth noise (2 mm along the view, independent per point) on a flat surface: each
// sample's depth alone zigzags the lifted strand along the DSLR ray; the fit along the piece
// (depth_fit_half_window_m) takes most of it out and leaves the pixels where they were.
TEST(LiftingTest, DepthFitAlongThePieceRemovesDepthNoise) {
  const StationCalibration s = TestStation();
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.f, 0.002f);
  std::vector<Eigen::Vector3f> cloud = PlanePoints(0.0, -0.05, 0.05, -0.05, 0.05, 0.002);
  for (auto& p : cloud) p.z() += noise(rng);
  const Strand2d st = StrandThrough(s, {{-0.02, -0.01, 0}, {0.0, 0.0, 0}, {0.02, 0.01, 0}});
  auto rms_and_tangents = [&](const LiftOptions& o, double* rms, double* aligned) {
    Result<LiftResult> r = LiftStrands(o, s, cloud, {st});
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_EQ(r->strands.size(), 1u);
    const auto& pts = r->strands[0].points;
    ASSERT_GT(pts.size(), 20u);
    double sq = 0;
    size_t ok = 0;
    const Eigen::Vector3d dir = (RayOnPlane(s, st.points.back(), 0) - RayOnPlane(s, st.points.front(), 0)).normalized();
    for (size_t k = 0; k < pts.size(); ++k) {
      sq += P(pts[k]).z() * P(pts[k]).z();  // the true surface is rig z = 0
      if (k + 1 < pts.size()) ok += std::abs((P(pts[k + 1]) - P(pts[k])).normalized().dot(dir)) > std::cos(20 * M_PI / 180);
      // The pixel stays: the point projects back onto the 2D strand's line within a pixel.
      const Eigen::Vector2d px = PixelOf(s, P(pts[k])), a = st.points.front(), b = st.points.back();
      const Eigen::Vector2d u = (b - a).normalized();
      EXPECT_LT(std::abs((px - a).x() * u.y() - (px - a).y() * u.x()), 2.0);
    }
    *rms = std::sqrt(sq / double(pts.size()));
    *aligned = double(ok) / double(pts.size() - 1);
  };
  LiftOptions off;
  off.depth_fit_half_window_m = 0;
  double rms_off = 0, rms_on = 0, aligned_off = 0, aligned_on = 0;
  rms_and_tangents(off, &rms_off, &aligned_off);
  rms_and_tangents(LiftOptions(), &rms_on, &aligned_on);
  EXPECT_LT(rms_on, 0.9 * rms_off) << rms_on << " vs " << rms_off;
  // Consecutive points (0.8 mm apart) within 20 deg of the strand: 0.57 without the fit, 0.72 with.
  EXPECT_GT(aligned_on, aligned_off + 0.1) << aligned_on << " vs " << aligned_off;
}

// The fit is a local quadratic: on a surface that curves (a cylinder of 4 cm radius seen side on,
// like a curl's outside) it follows the curve and does not flatten it.
TEST(LiftingTest, DepthFitFollowsACurvedSurface) {
  const StationCalibration s = TestStation();
  std::vector<Eigen::Vector3f> cloud;
  const double radius = 0.04;
  for (double y = -0.05; y <= 0.05; y += 0.001)
    for (double a = -1.2; a <= 1.2; a += 0.001 / radius)
      cloud.emplace_back(float(radius * std::sin(a)), float(y), float(radius * std::cos(a) - radius));
  std::vector<Eigen::Vector3d> on;
  for (double a = -0.9; a <= 0.9 + 1e-9; a += 0.1) on.emplace_back(radius * std::sin(a), 0.005, radius * std::cos(a) - radius);
  Result<LiftResult> r = LiftStrands(LiftOptions(), s, cloud, {StrandThrough(s, on)});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->strands.size(), 1u);
  double worst = 0;
  for (const auto& p : r->strands[0].points) {
    const Eigen::Vector3d q = P(p);
    worst = std::max(worst, std::abs(Eigen::Vector2d(q.x(), q.z() + radius).norm() - radius));
  }
  EXPECT_LT(worst, 0.0008) << "farthest lifted point from the cylinder";
}

TEST(LiftingTest, DepthFitOptionsAreChecked) {
  LiftOptions o;
  o.depth_fit_half_window_m = 0.0001;
  EXPECT_NE(o.Validate().message().find("depth_fit_half_window_m"), std::string::npos);
  o = LiftOptions();
  o.fallback_fit_weight = 1.5;
  EXPECT_NE(o.Validate().message().find("fallback_fit_weight"), std::string::npos);
}

TEST(LiftingTest, NonFinitePixelIsAnErrorNamingIt) {
  const StationCalibration s = TestStation();
  Strand2d st{{{1, 2}, {NAN, 3}}};
  Result<LiftResult> r = LiftStrands(LiftOptions(), s, PlanePoints(0, -0.01, 0.01, -0.01, 0.01, 0.002), {Strand2d{{{5, 5}}}, st});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("strand 1, point 1"), std::string::npos);
}

}  // namespace
}  // namespace hair::strands
