// The fusion stage's point-to-plane ICP against its peers on the same clouds, in the same run:
// PCL's IterativeClosestPointWithNormals and Open3D's RegistrationICP (point-to-plane); and, from an
// unknown start, our global registration (RegisterGlobally) beside Open3D's RANSAC feature
// registration followed by its ICP, on the bunny (from the identity and a quarter turn) and on a
// real Kinect frame split in two random halves, one moved by 30 degrees and 20 cm.
//   icp_bench [--bunny DIR] [--kinect DEPTH.tiff] [--no-global] [--source S.ply --target T.ply
//             --perturb-deg 1 --perturb-mm 10] [--repeat 5]
// The S/T pair must share one frame (station clouds hair-fuse wrote from the true rig), so the
// truth is the identity and the start is the perturbation.
#include <CLI/CLI.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "server/export/point_cloud_file.h"
#include "server/fusion/global_registration.h"
#include "server/fusion/icp.h"
#include "tests/bench/icp/peers.h"
#include "tests/support/split_scan.h"
#include "tests/support/test_data.h"

namespace {

using hair::PointCloud;
using hair::RigidTransform;
namespace fusion = hair::fusion;
namespace bench = hair::bench;

struct Case {
  std::string name;
  PointCloud source, target;
  RigidTransform init, truth;
  fusion::IcpOptions ours;
  double peer_distance_m = 0.05;
};

struct Row {
  std::string method;
  double time_s = 0;
  double rot_err_deg = 0, trans_err_mm = 0, fitness = 0, rmse_mm = 0;
  std::string note;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Row Score(const Case& c, const std::string& method, const Eigen::Matrix4d& m, std::vector<double> times, const std::string& note) {
  Row r;
  r.method = method;
  r.time_s = Median(std::move(times));
  const RigidTransform t = RigidTransform::FromMatrix(m);
  const hair::PoseError e = hair::ComparePoses(t, c.truth);
  r.rot_err_deg = e.rotation_deg, r.trans_err_mm = e.translation_m * 1e3;
  const auto s = fusion::EvaluateOverlap(c.source, c.target, t, c.ours.max_correspondence_m);
  r.fitness = s.fitness, r.rmse_mm = s.rmse_m * 1e3;
  r.note = note;
  return r;
}

void RunCase(const Case& c, int repeat) {
  std::printf("\n## %s: %zu source points, %zu target points; start %.2f deg / %.1f mm from the truth\n", c.name.c_str(), c.source.size(),
              c.target.size(), hair::ComparePoses(c.init, c.truth).rotation_deg, hair::ComparePoses(c.init, c.truth).translation_m * 1e3);
  std::vector<Row> rows;
  {
    std::vector<double> t;
    hair::Result<fusion::IcpResult> r = hair::InvalidArgument("not run");
    for (int k = 0; k < repeat; ++k) {
      r = fusion::AlignPointToPlane(c.ours, c.source, c.target, c.init);
      if (!r.ok()) {
        std::printf("hair-rig ICP: %s\n", r.status().ToString().c_str());
        return;
      }
      t.push_back(r->summary.time_s);
    }
    rows.push_back(
        Score(c, "hair-rig AlignPointToPlane (fusion defaults)", r->target_from_source.Matrix(), t,
              std::to_string(r->summary.iterations) + " iterations, " + std::to_string(r->summary.source_points_used) + " source points used"));
  }
  auto peer = [&](const std::string& name, auto&& fn) {
    std::vector<double> t;
    bench::PeerRun run;
    for (int k = 0; k < repeat; ++k) {
      run = fn();
      t.push_back(run.time_s);
    }
    if (run.note == "Open3D not built") {
      std::printf("%-58s  not built: libopen3d-dev was missing when CMake ran\n", name.c_str());
      return;
    }
    rows.push_back(Score(c, name, run.target_from_source, t, run.note));
  };
  const Eigen::Matrix4d init = c.init.Matrix();
  peer("PCL IterativeClosestPointWithNormals, defaults", [&] { return bench::PclPointToPlane(c.source, c.target, init, 0, 0); });
  peer("PCL IterativeClosestPointWithNormals, 50 iterations", [&] { return bench::PclPointToPlane(c.source, c.target, init, 0, 50); });
  char buf[96];
  std::snprintf(buf, sizeof buf, "PCL ...WithNormals, %.0f mm, 50 iterations", c.peer_distance_m * 1e3);
  peer(buf, [&] { return bench::PclPointToPlane(c.source, c.target, init, c.peer_distance_m, 50); });
  std::snprintf(buf, sizeof buf, "PCL ...WithNormals, %.0f mm, 50 iterations", c.ours.max_correspondence_m * 1e3);
  peer(buf, [&] { return bench::PclPointToPlane(c.source, c.target, init, c.ours.max_correspondence_m, 50); });
  for (double dist : {c.peer_distance_m, c.ours.max_correspondence_m}) {
    std::snprintf(buf, sizeof buf, "Open3D RegistrationICP point-to-plane, %.0f mm, 50 it.", dist * 1e3);
    peer(buf, [&] { return bench::Open3dPointToPlane(c.source, c.target, init, dist, 50); });
  }

  std::printf("%-58s %9s %9s %10s %8s %9s  %s\n", "method", "time s", "ratio", "rot err", "mm err", "fitness", "note");
  for (const Row& r : rows)
    std::printf("%-58s %9.4f %8.1fx %9.3f° %8.2f %9.3f  %s\n", r.method.c_str(), r.time_s, r.time_s / rows[0].time_s, r.rot_err_deg, r.trans_err_mm,
                r.fitness, r.note.c_str());
}

// From an unknown start: hair-rig's RegisterGlobally (FPFH, SampleConsensusPrerejective, our ICP)
// beside Open3D's RANSAC on FPFH matches and its ICP, both on the same voxel.
void RunGlobalCase(const std::string& name, const PointCloud& source, const PointCloud& target, const RigidTransform& truth, int repeat, int seed) {
  const hair::PoseError start = hair::ComparePoses(RigidTransform(), truth);
  std::printf("\n## global: %s: %zu source points, %zu target points; the identity is %.1f deg / %.0f mm from the truth\n", name.c_str(),
              source.size(), target.size(), start.rotation_deg, start.translation_m * 1e3);
  fusion::GlobalRegistrationOptions o;
  o.icp.source_voxel_m = 0;  // hair-fuse align's default
  o.seed = uint32_t(seed);
  std::vector<double> t, tc;
  hair::Result<fusion::GlobalRegistrationResult> r = hair::InvalidArgument("not run");
  for (int k = 0; k < repeat; ++k) {
    r = fusion::RegisterGlobally(o, source, target);
    if (!r.ok()) {
      std::printf("hair-rig RegisterGlobally: %s\n", r.status().ToString().c_str());
      return;
    }
    t.push_back(r->summary.time_s);
    tc.push_back(r->summary.features_time_s + r->summary.coarse_time_s);
  }
  const auto& s = r->summary;
  const double voxel = s.voxel_m, icp_distance = std::max(o.icp.initial_correspondence_m, o.refine_start_voxels * voxel);
  std::printf("voxel %.1f mm (hair-rig's automatic choice, given to both); Open3D's ICP within %.0f mm, hair-rig's from %.0f mm down to %.0f mm\n",
              voxel * 1e3, icp_distance * 1e3, icp_distance * 1e3, o.icp.max_correspondence_m * 1e3);
  std::printf("%-44s %8s %8s %10s %8s %10s %8s %9s  %s\n", "method", "time s", "coarse s", "coarse err", "c. mm", "rot err", "mm err", "fitness",
              "note");
  auto print = [&](const std::string& method, double time_s, double coarse_s, const RigidTransform& coarse, const RigidTransform& fine,
                   const std::string& note) {
    const hair::PoseError ec = hair::ComparePoses(coarse, truth), e = hair::ComparePoses(fine, truth);
    const double fit = fusion::EvaluateOverlap(source, target, fine, o.icp.max_correspondence_m).fitness;
    std::printf("%-44s %8.3f %8.3f %9.3f° %8.1f %9.3f° %8.2f %9.3f  %s\n", method.c_str(), time_s, coarse_s, ec.rotation_deg, ec.translation_m * 1e3,
                e.rotation_deg, e.translation_m * 1e3, fit, note.c_str());
  };
  print("hair-rig RegisterGlobally (PCL FPFH+SAC-PR)", Median(t), Median(tc), r->coarse_target_from_source, r->target_from_source,
        std::to_string(s.source_points_coarse) + " -> " + std::to_string(s.target_points_coarse) + " points, inliers " +
            std::to_string(int(s.coarse_inlier_share * 100 + 0.5)) + "%, " + hair::TerminationName(s.termination));
  std::vector<double> ot, otc;
  bench::PeerRun run;
  for (int k = 0; k < repeat; ++k) {
    run = bench::Open3dRansacThenIcp(source, target, voxel, icp_distance, seed);
    ot.push_back(run.time_s);
    otc.push_back(run.coarse_time_s);
  }
  if (run.note == "Open3D not built") {
    std::printf("Open3D RANSAC + ICP: not built: libopen3d-dev was missing when CMake ran\n");
    return;
  }
  print("Open3D RANSAC(FPFH) + RegistrationICP", Median(ot), Median(otc), RigidTransform::FromMatrix(run.coarse_target_from_source),
        RigidTransform::FromMatrix(run.target_from_source), run.note);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"icp_bench: hair-rig's point-to-plane ICP beside PCL's and Open3D's on the same clouds"};
  std::string bunny_dir, source_path, target_path;
  double perturb_deg = 1.0, perturb_mm = 10.0;
  int repeat = 5;
  uint64_t seed = 1;
  std::string kinect_tiff;
  double kinect_voxel_m = 0.01;
  bool no_global = false;
  app.add_option("--bunny", bunny_dir, "folder with bun0.pcd and bun4.pcd (default: tests/data/bunny/)");
  app.add_option("--source", source_path, "a station cloud (PLY) to move");
  app.add_option("--target", target_path, "a neighbouring station cloud in the same frame");
  app.add_option("--perturb-deg", perturb_deg, "start this far off in rotation, degrees");
  app.add_option("--perturb-mm", perturb_mm, "and this far in translation, millimetres");
  app.add_option("--seed", seed, "seed of the perturbation's axis and direction");
  app.add_option("--kinect", kinect_tiff, "a Kinect v1 depth TIFF to split and move by 30 deg and 20 cm (default: tests/data/kinect_frames' first)");
  app.add_option("--kinect-voxel", kinect_voxel_m, "the frame is thinned to this voxel first, metres (as the realdata test does)");
  app.add_flag("--no-global", no_global, "leave out the global registration cases");
  app.add_option("--repeat", repeat, "runs per method; the median time is reported")->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);
  const char* omp = std::getenv("OMP_NUM_THREADS");
  std::printf("# icp_bench: one thread for hair-rig and PCL; Open3D uses OpenMP with OMP_NUM_THREADS=%s\n", omp ? omp : "(unset: every core)");

  if (bunny_dir.empty()) bunny_dir = hair::testing::TestDataFile("bunny").string();
  if (!bunny_dir.empty()) {
    auto b0 = hair::ReadPointCloudFile(bunny_dir + "/bun0.pcd");
    auto b4 = hair::ReadPointCloudFile(bunny_dir + "/bun4.pcd");
    if (!b0.ok() || !b4.ok()) {
      std::fprintf(stderr, "icp_bench: %s\n", (!b0.ok() ? b0.status() : b4.status()).ToString().c_str());
      return 1;
    }
    Case c;
    c.name = "Stanford bunny bun0 -> bun4 from the identity (real scans; normals from 10 neighbours)";
    PointCloud s = *b0, t = *b4;
    s.normals.clear(), t.normals.clear();
    c.source = fusion::WithNormals(s, 10);
    c.target = fusion::WithNormals(t, 10);
    Eigen::Matrix4d g;
    g << 0.825336, 0, -0.564642, 0.037267, 0, 1, 0, 0, 0.564642, 0, 0.825336, 0.038325, 0, 0, 0, 1;
    c.truth = RigidTransform::FromMatrix(g);
    c.ours.source_voxel_m = 0;  // hair-fuse align's default: 397 points need no thinning
    c.peer_distance_m = c.ours.initial_correspondence_m;
    RunCase(c, repeat);
    if (!no_global) {
      RunGlobalCase("bunny bun0 -> bun4", c.source, c.target, c.truth, repeat, int(seed));
      const RigidTransform turn(Eigen::Matrix3d(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY())), Eigen::Vector3d::Zero());
      PointCloud turned = c.source;
      for (size_t i = 0; i < turned.size(); ++i) {
        turned.points[i] = (turn * turned.points[i].cast<double>()).cast<float>();
        turned.normals[i] = (turn.R() * turned.normals[i].cast<double>()).cast<float>();
      }
      RunGlobalCase("bunny bun0 turned 90 deg about +Y -> bun4", turned, c.target, c.truth * turn.Inverse(), repeat, int(seed));
    }
  }
  if (kinect_tiff.empty()) kinect_tiff = hair::testing::TestDataFile("kinect_frames/frame_20121214T142255.814212_depth.tiff").string();
  if (!no_global && !kinect_tiff.empty()) {
    auto frame = hair::testing::LoadKinectDepthFrame(kinect_tiff);
    if (!frame.ok()) {
      std::fprintf(stderr, "icp_bench: %s\n", frame.status().ToString().c_str());
      return 1;
    }
    const PointCloud room = fusion::ThinCloud(*frame, kinect_voxel_m);
    for (uint64_t k : {seed, seed + 1}) {
      hair::testing::SplitScan split = hair::testing::SplitAndMove(room, 30, 0.2, k);
      split.source = fusion::WithNormals(split.source, 10);
      split.target = fusion::WithNormals(split.target, 10);
      char name[160];
      std::snprintf(name, sizeof name, "Kinect frame (%zu points, %.0f mm voxel) split in halves (seed %llu), one moved 30 deg + 20 cm",
                    frame->size(), kinect_voxel_m * 1e3, (unsigned long long)k);
      RunGlobalCase(name, split.source, split.target, split.truth, repeat, int(seed));
    }
  }
  if (!source_path.empty() && !target_path.empty()) {
    auto s = hair::ReadPointCloudFile(source_path);
    auto t = hair::ReadPointCloudFile(target_path);
    if (!s.ok() || !t.ok()) {
      std::fprintf(stderr, "icp_bench: %s\n", (!s.ok() ? s.status() : t.status()).ToString().c_str());
      return 1;
    }
    Case c;
    c.name = "station clouds " + source_path + " -> " + target_path;
    c.source = *s, c.target = *t;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    Eigen::Vector3d axis(g(rng), g(rng), g(rng)), dir(g(rng), g(rng), g(rng));
    // A start off by the perturbation about the source's centre, as a stale calibration would be.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : c.source.points) centre += p.cast<double>();
    centre /= double(c.source.size());
    const Eigen::Matrix3d r = Eigen::AngleAxisd(perturb_deg * M_PI / 180, axis.normalized()).toRotationMatrix();
    c.init = RigidTransform(r, centre - r * centre + dir.normalized() * perturb_mm * 1e-3);
    c.peer_distance_m = c.ours.initial_correspondence_m;
    RunCase(c, repeat);
  }
  return 0;
}
