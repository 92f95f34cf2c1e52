#include "server/calib/network.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "common/geometry/camera.h"
#include "server/calib/board_depth.h"
#include "server/calib/dslr_map.h"

namespace hair::calib {
namespace {

// Four stations a quarter turn apart on a 1.2 m circle, looking at its centre; boards between
// neighbours turned towards both, and one in front of each station.
struct Ring {
  std::vector<StationCalibration> truth;
  std::vector<RigidTransform> rig_from_board;
  std::vector<std::string> names;
};

Intrinsics MakeK(int w, int h, double f, double k1) {
  Intrinsics k;
  k.width = w, k.height = h, k.fx = f, k.fy = f * 1.001, k.cx = w / 2.0 + 3, k.cy = h / 2.0 - 2;
  k.distortion = {k1, -k1 / 3, 0.0005, -0.0003, 0};
  return k;
}

RigidTransform LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d(0, 1, 0).cross(z).normalized();  // y down
  Eigen::Matrix3d r;
  r.col(0) = x, r.col(1) = z.cross(x), r.col(2) = z;
  return RigidTransform(r, eye);  // world_from_camera
}

Ring MakeRing() {
  Ring g;
  for (int s = 0; s < 4; ++s) {
    StationCalibration sc;
    sc.station_id = s + 1;
    const double a = s * M_PI / 2;
    sc.rig_from_station = LookAt(Eigen::Vector3d(1.2 * std::sin(a), 0.05 * s, -1.2 * std::cos(a)), Eigen::Vector3d(0, 0, 0));
    sc.ir = MakeK(640, 480, 580, -0.05);
    sc.ir_to_depth_offset_px = Eigen::Vector2d(5, 4);
    sc.depth = sc.ir;
    sc.depth.cx -= 5, sc.depth.cy -= 4;
    sc.rgb = MakeK(640, 480, 522, 0.08);
    sc.dslr = MakeK(4752, 3168, 4228, -0.03);
    sc.rgb_from_depth =
        RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitY())), Eigen::Vector3d(-0.025, 0.001, 0.0005));
    sc.dslr_from_rgb =
        RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d(1, 2, 0).normalized())), Eigen::Vector3d(0.0, -0.12, 0.02));
    g.truth.push_back(sc);
  }
  // Boards 0.7 m out from the centre: in front of each station and between each pair, tilted a
  // little differently each time, the board's centre on the line of sight.
  int n = 0;
  for (int k = 0; k < 8; ++k)
    for (int tilt = -2; tilt <= 2; ++tilt) {
      const double a = k * M_PI / 4;
      const double r = k % 2 ? 0.15 : 0.45;  // the pair boards near the centre, where both stations see them at about 50 degrees
      const Eigen::Vector3d centre(r * std::sin(a), 0.04 * tilt, -r * std::cos(a));
      RigidTransform face = LookAt(centre, Eigen::Vector3d(1.5 * std::sin(a), 0.1 * tilt, -1.5 * std::cos(a)));
      face = face * RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * tilt, Eigen::Vector3d::UnitX())), Eigen::Vector3d(-0.16, -0.1, 0));
      // The board's +z points away from the cameras (its printed side faces -z).
      g.rig_from_board.push_back(face *
                                 RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.32, 0, 0)));
      g.names.push_back("board-" + std::to_string(n++));
    }
  return g;
}

NetworkProblem Observe(const Ring& g, double pixel_noise, double depth_noise_per_m2, uint64_t seed) {
  NetworkProblem p;
  p.board = BoardSpec{};
  p.stations = g.truth;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0, 1);
  const auto object = p.board.ObjectPoints();
  for (size_t s = 0; s < g.truth.size(); ++s) {
    const StationCalibration& sc = g.truth[s];
    for (size_t b = 0; b < g.rig_from_board.size(); ++b) {
      const RigidTransform depth_from_board = sc.rig_from_station.Inverse() * g.rig_from_board[b];
      // Seen only from the printed side, at under 63 degrees.
      const Eigen::Vector3d normal = depth_from_board.R().col(2);
      if (normal.dot(depth_from_board.translation.normalized()) < 0.45) continue;
      for (NetworkCamera cam : {NetworkCamera::kIr, NetworkCamera::kRgb, NetworkCamera::kDslr}) {
        NetworkProblem::Corners c{s, cam, g.names[b], {}};
        bool inside = true;
        for (const auto& o : object) {
          Eigen::Vector3d x = depth_from_board * o;
          const Intrinsics* k = &sc.ir;
          if (cam != NetworkCamera::kIr) x = sc.rgb_from_depth * x, k = &sc.rgb;
          if (cam == NetworkCamera::kDslr) x = sc.dslr_from_rgb * x, k = &sc.dslr;
          auto px = Project(*k, x);
          if (!px || px->x() < 10 || px->y() < 10 || px->x() > k->width - 10 || px->y() > k->height - 10) inside = false;
          if (px) c.corners.push_back(*px + pixel_noise * Eigen::Vector2d(unit(rng), unit(rng)));
        }
        if (inside) p.corners.push_back(std::move(c));
      }
      // Depth readings on the board: a grid of depth pixels whose rays meet it.
      NetworkProblem::Surface surf{s, g.names[b], {}};
      const Eigen::Vector3d n = depth_from_board.R().col(2), q = depth_from_board.translation;
      for (double bx = 0.02; bx < 0.30; bx += 0.015)
        for (double by = 0.02; by < 0.18; by += 0.015) {
          auto px = Project(sc.depth, depth_from_board * Eigen::Vector3d(bx, by, 0));
          if (!px) continue;
          const Eigen::Vector2d pix(std::round(px->x()), std::round(px->y()));
          const Eigen::Vector3d ray = PixelRay(sc.depth, pix);
          double z = (n.dot(q) / n.dot(ray)) * ray.z();
          z += depth_noise_per_m2 * z * z * unit(rng);
          surf.readings.emplace_back(pix.x(), pix.y(), z);
        }
      p.surfaces.push_back(std::move(surf));
    }
  }
  return p;
}

// The start a pairwise chain would give: every pose off by about 1 degree and 1 cm, every
// camera's focal length by 0.5 % and principal point by 3 px.
void Perturb(NetworkProblem* p, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  auto jitter = [&](const RigidTransform& t, double deg, double m) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    return t *
           RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, axis)), m * Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
  };
  for (size_t s = 0; s < p->stations.size(); ++s) {
    StationCalibration& sc = p->stations[s];
    if (s != p->fixed_station) sc.rig_from_station = jitter(sc.rig_from_station, 1.0, 0.01);
    sc.rgb_from_depth = jitter(sc.rgb_from_depth, 0.3, 0.003);
    sc.dslr_from_rgb = jitter(sc.dslr_from_rgb, 0.3, 0.003);
    for (Intrinsics* k : {&sc.ir, &sc.rgb, &sc.dslr}) k->fx *= 1.005, k->fy *= 0.996, k->cx += 3 * u(rng), k->cy += 3 * u(rng);
    sc.ir_to_depth_offset_px = Eigen::Vector2d(2, 1);  // not the Kinect's 5, 4
  }
}

double WorstStationError(const std::vector<StationCalibration>& est, const std::vector<StationCalibration>& truth, double* worst_mm) {
  double worst = 0;
  *worst_mm = 0;
  for (size_t s = 0; s < est.size(); ++s) {
    PoseError e = ComparePoses(est[s].rig_from_station, truth[s].rig_from_station);
    worst = std::max(worst, e.rotation_deg);
    *worst_mm = std::max(*worst_mm, e.translation_m * 1e3);
  }
  return worst;
}

TEST(NetworkOptions, DefaultsAreValid) { EXPECT_TRUE(NetworkOptions{}.Validate().ok()); }

TEST(NetworkRefinement, RecoversTheRigFromAPerturbedStartOnExactObservations) {
  Ring g = MakeRing();
  NetworkProblem p = Observe(g, 0, 0, 1);
  ASSERT_GT(p.corners.size(), 40u);
  Perturb(&p, 7);
  double mm0 = 0;
  const double deg0 = WorstStationError(p.stations, g.truth, &mm0);
  auto r = RefineNetwork({}, p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  double mm = 0;
  const double deg = WorstStationError(r->stations, g.truth, &mm);
  std::printf("exact observations: worst station %.3f deg %.2f mm before, %.6f deg %.4f mm after (%d iterations)\n", deg0, mm0, deg, mm,
              r->summary.iterations);
  EXPECT_TRUE(r->summary.converged()) << r->summary.BriefReport();
  EXPECT_GT(deg0, 0.5);
  EXPECT_LT(deg, 1e-4);
  EXPECT_LT(mm, 1e-3);
  for (size_t s = 0; s < g.truth.size(); ++s) {
    EXPECT_NEAR(r->stations[s].dslr.fx, g.truth[s].dslr.fx, 0.05);
    EXPECT_NEAR(r->stations[s].ir.cx, g.truth[s].ir.cx, 0.01);
    EXPECT_NEAR(r->stations[s].depth.cx, g.truth[s].depth.cx, 0.01);
    EXPECT_NEAR((r->stations[s].ir_to_depth_offset_px - g.truth[s].ir_to_depth_offset_px).norm(), 0, 1e-3);
    EXPECT_LT(ComparePoses(r->stations[s].dslr_from_rgb, g.truth[s].dslr_from_rgb).rotation_deg, 1e-4);
  }
  EXPECT_LT(r->rms.at("station_2_dslr"), 1e-4);
}

TEST(NetworkRefinement, UnderCornerAndKinectDepthNoiseMeetsTheCalibrationTargets) {
  Ring g = MakeRing();
  for (uint64_t seed : {1, 2}) {
    NetworkProblem p = Observe(g, 0.1, 1.4e-3, seed);
    Perturb(&p, seed + 10);
    auto r = RefineNetwork({}, p);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    double mm = 0;
    const double deg = WorstStationError(r->stations, g.truth, &mm);
    double worst_offset = 0;
    for (size_t s = 0; s < g.truth.size(); ++s)
      worst_offset = std::max(worst_offset, (r->stations[s].ir_to_depth_offset_px - g.truth[s].ir_to_depth_offset_px).norm());
    std::printf(
        "seed %llu, 0.1 px corners, 1.4e-3 z^2 depth: worst station %.4f deg %.3f mm, IR-to-depth offset %.3f px (from 2, 1), station 2 DSLR RMS "
        "%.3f px, "
        "depth-to-plane RMS %.2f mm\n",
        (unsigned long long)seed, deg, mm, worst_offset, r->rms.at("station_2_dslr"), r->rms.at("station_2_depth_plane"));
    EXPECT_LT(worst_offset, 0.3);
    EXPECT_LT(deg, 0.2);
    EXPECT_LT(mm, 2.0);
    EXPECT_LT(r->rms.at("station_2_dslr"), 0.5);
  }
}

// Two Ceres iterations from a start half a degree off cannot meet the tolerances: that is the
// summary's termination, with the start's stations handed back, not an error.
TEST(NetworkRefinement, RunningOutOfIterationsIsNoConvergenceNotAnError) {
  Ring g = MakeRing();
  NetworkProblem p = Observe(g, 0, 0, 1);
  Perturb(&p, 7);
  NetworkOptions o;
  o.max_iterations = 2;
  auto r = RefineNetwork(o, p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kNoConvergence) << r->summary.BriefReport();
  EXPECT_NE(r->summary.message.find("did not converge"), std::string::npos) << r->summary.message;
  ASSERT_EQ(r->stations.size(), p.stations.size());
  EXPECT_LT(ComparePoses(r->stations[1].rig_from_station, p.stations[1].rig_from_station).rotation_deg, 1e-12);
}

TEST(NetworkRefinement, AStationNoBoardReachesIsAnErrorThatNamesIt) {
  Ring g = MakeRing();
  NetworkProblem p = Observe(g, 0, 0, 1);
  std::erase_if(p.corners, [](const NetworkProblem::Corners& c) { return c.station == 2; });
  auto r = RefineNetwork({}, p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("station 3"), std::string::npos) << r.status().ToString();
  NetworkOptions bad;
  bad.pixel_loss_px = 0;
  EXPECT_FALSE(RefineNetwork(bad, Observe(g, 0, 0, 1)).ok());
}

TEST(BoardDepth, LiftsCornersOntoATiltedPlaneThroughTheOffset) {
  Intrinsics k = MakeK(640, 480, 580, 0);
  const Eigen::Vector2d offset(5, 4);
  Intrinsics depth_k = k;
  depth_k.cx -= 5, depth_k.cy -= 4;
  // The plane z = 1 + 0.3 x, in quarter millimetres.
  DepthPatch patch;
  patch.x0 = 100, patch.y0 = 80, patch.width = 300, patch.height = 250, patch.unit_m = 0.25e-3;
  patch.data.resize(size_t(patch.width * patch.height));
  for (int v = 0; v < patch.height; ++v)
    for (int u = 0; u < patch.width; ++u) {
      const Eigen::Vector3d ray = PixelRay(depth_k, Eigen::Vector2d(u + patch.x0, v + patch.y0));
      const double t = 1 / (ray.z() - 0.3 * ray.x());
      patch.data[size_t(v * patch.width + u)] = uint16_t(std::lround(t * ray.z() / patch.unit_m));
    }
  std::vector<Eigen::Vector2d> ir{{250, 200}, {300.5, 220.25}, {102, 82}};
  auto lifted = LiftCorners(patch, depth_k, ir, offset);
  ASSERT_TRUE(lifted[0] && lifted[1]);
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d p = *lifted[size_t(i)];
    EXPECT_NEAR(p.z(), 1 + 0.3 * p.x(), 2e-4);
    auto back = Project(depth_k, p);
    EXPECT_NEAR((*back - (ir[size_t(i)] - offset)).norm(), 0, 1e-6);
  }
  EXPECT_FALSE(lifted[2]) << "a corner at the patch's edge has too few readings";
}

TEST(PiecewiseLinearMap, IsExactForAnAffineMapAndExtrapolatesOutside) {
  std::vector<Eigen::Vector2d> rgb, dslr;
  Eigen::Matrix<double, 2, 3> a;
  a << 7.9, 0.3, 120, -0.2, 8.1, 40;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) {
      rgb.emplace_back(200 + 20 * c + 0.3 * r, 150 + 19 * r);
      dslr.push_back(a * Eigen::Vector3d(rgb.back().x(), rgb.back().y(), 1));
    }
  auto m = PiecewiseLinearMap::Build(rgb, dslr);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_GE(m->triangles(), 80u);
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(255.5, 201.2), Eigen::Vector2d(10, 10), Eigen::Vector2d(630, 470)})
    EXPECT_NEAR((m->Map(p) - a * Eigen::Vector3d(p.x(), p.y(), 1)).norm(), 0, 1e-6) << p.transpose();
  EXPECT_FALSE(PiecewiseLinearMap::Build({{0, 0}, {1, 1}, {2, 2}}, {{0, 0}, {1, 1}, {2, 2}}).ok());
  EXPECT_FALSE(PiecewiseLinearMap::Build({{0, 0}, {1, 1}}, {{0, 0}, {1, 1}}).ok());
}

}  // namespace
}  // namespace hair::calib
