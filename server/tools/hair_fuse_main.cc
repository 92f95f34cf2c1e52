// hair-fuse: the fusion stage on its own (thesis §3.2, §3.3.2).
//   hair-fuse session --session DIR --calibration rig.yaml --out DIR [--background auto|face|volume|none]
//             [--drift-warn-deg 0.5 --drift-warn-mm 5] [--determined-ratio 0.05] [--json]
//   hair-fuse align --source A.pcd --target B.ply [--init T] [--global | --no-global] [--json]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "common/core/logging.h"
#include "common/io/rig_calibration.h"
#include "server/export/point_cloud_file.h"
#include "server/fusion/fuse.h"
#include "server/fusion/global_registration.h"
#include "server/pipeline/fuse_session.h"
#include "server/tools/tool_output.h"

using nlohmann::json;
namespace fusion = hair::fusion;

namespace {

bool g_json = false;

int Fail(const hair::Status& s) { return hair::tools::ReportFailure("hair-fuse", s, g_json); }

json MatrixJson(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

// --init: a file holding a 4x4 row-major matrix, or the 16 numbers themselves (spaces or commas).
hair::Result<hair::RigidTransform> ParseInit(const std::string& arg) {
  std::string text = arg;
  std::ifstream f(arg);
  if (f) {
    std::stringstream ss;
    ss << f.rdbuf();
    text = ss.str();
  }
  for (char& c : text)
    if (c == ',' || c == ';' || c == '[' || c == ']') c = ' ';
  std::istringstream in(text);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  if (!in.eof()) return hair::InvalidArgument("--init '" + arg + "': not a number in it; expected 16 numbers of a row-major 4x4 matrix");
  if (v.size() != 16) return hair::InvalidArgument("--init: " + std::to_string(v.size()) + " numbers, expected 16 (a row-major 4x4 matrix)");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[size_t(4 * r + c)];
  const Eigen::Matrix3d rot = m.topLeftCorner<3, 3>();
  if ((rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm() > 1e-3 || rot.determinant() < 0)
    return hair::InvalidArgument("--init: the upper-left 3x3 is not a rotation (R^T R != I or det < 0)");
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) return hair::InvalidArgument("--init: the last row must be 0 0 0 1");
  return hair::RigidTransform(Eigen::Matrix3d(rot), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

// Normals from the file where it has them, else from the k nearest points.
hair::Result<hair::PointCloud> ReadWithNormals(const std::string& path, int normal_k) {
  auto c = hair::ReadPointCloudFile(path);
  if (!c.ok()) return c.status();
  bool has = c->normals.size() == c->size();
  for (size_t i = 0; has && i < c->normals.size(); ++i) has = c->normals[i].allFinite() && c->normals[i].squaredNorm() >= 0.5f;
  return has ? *c : fusion::WithNormals(*c, normal_k);
}

// What produced the pose hair-fuse align prints, and how well it fits.
struct AlignOutcome {
  std::string pose_from;  // "global+icp", "icp from init" or "icp from identity"
  bool global_ran = false;
  fusion::GlobalRegistrationSummary global;
  hair::RigidTransform target_from_source;
  fusion::IcpSummary icp;
  fusion::OverlapScore score;
  double time_s = 0;  // both steps
};

// The global step first where asked (and ICP from its pose); ICP from --init or the identity
// otherwise, or when the global step found no pose.
hair::Result<AlignOutcome> RunAlign(const fusion::GlobalRegistrationOptions& g, bool use_global, const hair::PointCloud& src,
                                    const hair::PointCloud& tgt, const std::optional<hair::RigidTransform>& init) {
  AlignOutcome out;
  if (use_global) {
    auto r = fusion::RegisterGlobally(g, src, tgt);
    if (!r.ok()) return r.status();
    out.global_ran = true;
    out.global = r->summary;
    if (r->summary.termination != hair::Termination::kFailed) {
      out.pose_from = "global+icp";
      out.target_from_source = r->target_from_source;
      out.icp = r->summary.icp;
      out.score = {r->summary.fitness, r->summary.rmse_m, 0};
      out.time_s = r->summary.time_s;
      return out;
    }
    spdlog::warn("global registration found no pose ({}); ICP from {}", r->summary.message, init ? "--init" : "the identity");
  }
  auto r = fusion::AlignPointToPlane(g.icp, src, tgt, init.value_or(hair::RigidTransform()));
  if (!r.ok()) return r.status();
  out.pose_from = init ? "icp from init" : "icp from identity";
  out.target_from_source = r->target_from_source;
  out.icp = r->summary;
  out.score = fusion::EvaluateOverlap(src, tgt, r->target_from_source, g.icp.max_correspondence_m);
  out.time_s = out.global.time_s + r->summary.time_s;
  return out;
}

json GlobalJson(const AlignOutcome& o) {
  if (!o.global_ran) return nullptr;
  const auto& s = o.global;
  return json{{"termination", hair::TerminationName(s.termination)},
              {"message", s.message},
              {"voxel_mm", s.voxel_m * 1e3},
              {"source_points", s.source_points_coarse},
              {"target_points", s.target_points_coarse},
              {"inliers", s.coarse_inliers},
              {"inlier_share", s.coarse_inlier_share},
              {"fitness", s.coarse_fitness},
              {"features_time_s", s.features_time_s},
              {"consensus_time_s", s.coarse_time_s},
              {"time_s", s.time_s}};
}

void PrintAlign(const AlignOutcome& o, const std::string& source_path, const std::string& target_path, size_t source_points, size_t target_points,
                double max_distance_m) {
  const auto& s = o.icp;
  if (g_json) {
    hair::tools::PrintJson(json{{"ok", s.termination != hair::Termination::kFailed},
                                {"source", source_path},
                                {"target", target_path},
                                {"source_points", source_points},
                                {"target_points", target_points},
                                {"pose_from", o.pose_from},
                                {"global", GlobalJson(o)},
                                {"target_from_source", MatrixJson(o.target_from_source.Matrix())},
                                {"rotation_deg", o.target_from_source.RotationAngleDeg()},
                                {"fitness", o.score.fitness},
                                {"rmse_mm", o.score.rmse_m * 1e3},
                                {"max_correspondence_m", max_distance_m},
                                {"termination", hair::TerminationName(s.termination)},
                                {"message", s.message},
                                {"iterations", s.iterations},
                                {"point_to_plane_rmse_mm", s.rmse_m * 1e3},
                                {"icp_time_s", s.time_s},
                                {"time_s", o.time_s}});
    return;
  }
  std::cout << "target_from_source:\n" << o.target_from_source.Matrix() << "\n";
  std::cout << "pose from " << o.pose_from << "\n";
  if (o.global_ran) {
    const auto& g = o.global;
    std::cout << "global step: " << hair::TerminationName(g.termination) << ", voxel " << g.voxel_m * 1e3 << " mm, " << g.source_points_coarse
              << " -> " << g.target_points_coarse << " points, inliers " << g.coarse_inliers << " (" << g.coarse_inlier_share * 100 << "%), fitness "
              << g.coarse_fitness << ", " << g.features_time_s << " s features + " << g.coarse_time_s << " s consensus";
    if (g.termination == hair::Termination::kFailed) std::cout << " (" << g.message << ")";
    std::cout << "\n";
  }
  std::cout << "rotation " << o.target_from_source.RotationAngleDeg() << " deg; fitness " << o.score.fitness << ", RMSE " << o.score.rmse_m * 1e3
            << " mm within " << max_distance_m * 1e3 << " mm\n"
            << s.BriefReport() << "\n";
}

int Align(const std::string& source_path, const std::string& target_path, const std::string& init_arg, const fusion::GlobalRegistrationOptions& g,
          bool use_global, int normal_k) {
  std::optional<hair::RigidTransform> init;
  if (!init_arg.empty()) {
    auto t = ParseInit(init_arg);
    if (!t.ok()) return Fail(t.status());
    init = *t;
  }
  auto src = ReadWithNormals(source_path, normal_k);
  if (!src.ok()) return Fail(src.status());
  auto tgt = ReadWithNormals(target_path, normal_k);
  if (!tgt.ok()) return Fail(tgt.status());
  auto o = RunAlign(g, use_global, *src, *tgt, init);
  if (!o.ok()) return Fail(o.status());
  PrintAlign(*o, source_path, target_path, src->size(), tgt->size(), g.icp.max_correspondence_m);
  return o->icp.termination == hair::Termination::kFailed ? 2 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-fuse: station clouds, background removal, ICP refinement and the 360° merge"};
  app.require_subcommand(1);
  app.add_flag("--json", g_json, "print one JSON object");
  std::string log_level = "warn";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");

  fusion::FusionOptions fo;
  auto* ses = app.add_subcommand("session", "fuse one hair session with a rig calibration into fused.ply and per-station clouds");
  std::string session_dir, calib_path, out_dir, background = "auto", cascade = hair::pipeline::kDefaultFaceCascade;
  bool no_refine = false, no_dslr = false;
  ses->add_option("--session", session_dir, "the hair session folder")->required()->check(CLI::ExistingDirectory);
  ses->add_option("--calibration", calib_path, "the rig calibration YAML")->required()->check(CLI::ExistingFile);
  ses->add_option("--out", out_dir, "folder for fused.ply, station-N.ply, fusion.json and rig-fused.yaml")->required();
  ses->add_option("--background", background, "auto (face box, else capture volume), face, volume or none")
      ->check(CLI::IsMember({"auto", "face", "volume", "none"}));
  ses->add_option("--cascade", cascade, "OpenCV face cascade XML (Debian opencv-data)");
  ses->add_option("--front-station", fo.front_station, "the station whose Kinect RGB the face cascade runs on");
  ses->add_flag("--no-refine", no_refine, "keep the calibrated poses: no ICP, no pose graph");
  ses->add_flag("--no-dslr", no_dslr, "colour the points from the Kinect RGB only");
  ses->add_option("--voxel", fo.voxel_m, "voxel side of the merged cloud, metres (0 = keep every point)")->check(CLI::Range(0.0, 0.05));
  ses->add_option("--volume-radius", fo.volume.radius_m, "capture volume radius around the rig centre, metres")->check(CLI::Range(0.05, 2.0));
  ses->add_option("--icp-distance", fo.icp.max_correspondence_m, "final ICP correspondence distance, metres")->check(CLI::Range(0.001, 0.1));
  ses->add_option("--icp-start-distance", fo.icp.initial_correspondence_m, "first ICP correspondence distance, metres")
      ->check(CLI::Range(0.001, 0.5));
  ses->add_option("--icp-min-eigen-ratio", fo.icp.min_eigen_ratio, "ICP step directions weaker than this share of the strongest stay put")
      ->check(CLI::Range(0.0, 0.99));
  ses->add_option("--icp-max-roughness", fo.icp_max_roughness_m, "ICP uses points whose depth is smoother than this, metres (0 = all)")
      ->check(CLI::Range(0.0, 0.05));
  ses->add_option("--prior-deg", fo.graph.prior_rotation_deg, "pose graph: how far a station may turn from its calibrated pose, one sigma, degrees")
      ->check(CLI::Range(1e-3, 45.0));
  ses->add_option("--prior-mm", fo.graph.prior_translation_m, "pose graph: how far a station may move from its calibrated pose, one sigma, metres")
      ->check(CLI::Range(1e-5, 1.0));
  ses->add_option("--icp-max-incidence", fo.icp_max_incidence_deg, "ICP uses points whose normal is within this of the line of sight, degrees")
      ->check(CLI::Range(1.0, 90.0));
  ses->add_flag("--icp-symmetric,!--no-icp-symmetric", fo.icp.symmetric,
                "ICP along the mean of both points' normals (symmetric point-to-plane, the default), or along the target's alone");
  ses->add_flag("--joint-icp,!--pairwise-icp", fo.joint_icp,
                "refine every station at once with joint ICP (the default), or in passes of pairwise ICP and the pose graph");
  ses->add_option("--icp-source-voxel", fo.icp.source_voxel_m, "ICP thins each source to one point per voxel of this side, metres (0 = every point)")
      ->check(CLI::Range(0.0, 0.05));
  ses->add_option("--icp-robust-scale", fo.icp.min_robust_scale_m, "ICP's robust weights never cut closer than this, metres")->check(CLI::Range(1e-4, 0.05));
  ses->add_option("--joint-min-eigen-ratio", fo.joint_min_eigen_ratio, "joint ICP step directions weaker than this share of the strongest stay put")
      ->check(CLI::Range(0.0, 0.99));
  ses->add_option("--icp-iterations", fo.icp.max_iterations, "ICP's Gauss-Newton steps at most (joint or per pair)")->check(CLI::Range(1, 1000));
  ses->add_option("--refine-passes", fo.refine_passes, "ICP and pose-graph passes at most, each from the poses the last ended at")
      ->check(CLI::Range(1, 20));
  ses->add_option("--threads", fo.threads, "threads for stations and pairs")->check(CLI::Range(1, 64));
  double drift_warn_mm = fo.drift_warning_m * 1e3;
  ses->add_option("--drift-warn-deg", fo.drift_warning_deg,
                  "warn (recalibrate) when a station's refined pose turned more than this from the calibration, degrees")
      ->check(CLI::Range(1e-3, 45.0));
  ses->add_option("--drift-warn-mm", drift_warn_mm,
                  "warn (recalibrate) when a station's refined origin moved more than this from the calibration, millimetres")
      ->check(CLI::Range(1e-3, 1000.0));
  ses->add_option("--determined-ratio", fo.determined_min_eigen_ratio,
                  "a station's pose is determined when its registration's smallest information eigenvalue is at least this share of the largest")
      ->check(CLI::Range(0.0, 0.99));

  auto* al = app.add_subcommand("align",
                                "registers two PCD/PLY clouds: FPFH global registration from an unknown start (unless --init), then "
                                "point-to-plane ICP; prints the transform, which step produced it, fitness and RMSE");
  std::string source_path, target_path, init_arg;
  fusion::GlobalRegistrationOptions global;
  fusion::IcpOptions& icp = global.icp;
  icp.source_voxel_m = 0;
  bool force_global = false, no_global = false;
  int normal_k = 10;
  al->add_option("--source", source_path, "the cloud to move, .pcd or .ply")->required();
  al->add_option("--target", target_path, "the cloud that stays, .pcd or .ply")->required();
  al->add_option("--init", init_arg,
                 "initial target_from_source: a file with a row-major 4x4 matrix, or its 16 numbers; ICP starts there and "
                 "the global step is skipped (without it: global step, then ICP)");
  al->add_option("--max-distance", icp.max_correspondence_m, "final correspondence distance, metres; fitness and RMSE count pairs within it")
      ->check(CLI::Range(1e-5, 10.0));
  al->add_option("--start-distance", icp.initial_correspondence_m, "correspondence distance of the first iteration, metres")
      ->check(CLI::Range(1e-5, 10.0));
  al->add_option("--voxel", icp.source_voxel_m, "thin the source to one point per voxel of this side, metres (0 = every point)")
      ->check(CLI::Range(0.0, 1.0));
  al->add_option("--max-iterations", icp.max_iterations, "Gauss-Newton steps at most")->check(CLI::Range(1, 10000));
  al->add_option("--normal-neighbours", normal_k, "neighbours for normals when a cloud has none")->check(CLI::Range(3, 200));
  auto* fg = al->add_flag("--global", force_global, "run the global registration even with --init");
  al->add_flag("--no-global", no_global, "no global registration: ICP from --init or the identity")->excludes(fg);
  al->add_option("--global-voxel", global.voxel_m, "voxel of the global step's features, metres (0 = about 2500 source points)")
      ->check(CLI::Range(0.0, 10.0));
  al->add_option("--global-samples", global.max_samples, "sample consensus draws at most this many samples")->check(CLI::Range(100, 10000000));
  al->add_option("--seed", global.seed, "seed of the global step's samples");
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-fuse", log_level);

  if (*al) {
    if (icp.initial_correspondence_m < icp.max_correspondence_m) icp.initial_correspondence_m = icp.max_correspondence_m;
    const bool use_global = force_global || (!no_global && init_arg.empty());
    return Align(source_path, target_path, init_arg, global, use_global, normal_k);
  }

  auto method = fusion::ParseBackgroundMethod(background);
  if (!method.ok()) return Fail(method.status());
  fo.background = *method;
  fo.drift_warning_m = drift_warn_mm * 1e-3;
  fo.refine = !no_refine;
  fo.dslr_texture = !no_dslr;
  if (fo.background == fusion::BackgroundMethod::kAuto || fo.background == fusion::BackgroundMethod::kFace) {
    auto xml = hair::pipeline::ReadFaceCascade(cascade);
    if (!xml.ok()) return Fail(xml.status());
    fo.face_cascade_xml = *xml;
  }
  auto rig = hair::ReadRigCalibration(calib_path);
  if (!rig.ok()) return Fail(rig.status());
  auto inputs = hair::pipeline::LoadFusionInputs(session_dir, fo.threads);
  if (!inputs.ok()) return Fail(inputs.status());
  for (const auto& s : inputs->skipped) spdlog::warn("skipping {}", s);
  auto r = fusion::FuseStations(fo, *rig, inputs->stations);
  if (!r.ok()) return Fail(r.status());
  auto w = hair::pipeline::WriteFusionOutputs(out_dir, *r, *inputs);
  if (!w.ok()) return Fail(w);
  for (const auto& d : r->summary.drift_warnings) spdlog::warn("{}", d);
  if (g_json) {
    auto j = json::parse(hair::pipeline::FusionSummaryJson(*r, *inputs));
    j["ok"] = true;
    j["out"] = out_dir;
    hair::tools::PrintJson(j);
  } else {
    const auto& s = r->summary;
    for (const auto& st : s.stations) {
      std::cout << "station " << st.station_id << ":";
      for (const auto& f : st.steps) std::cout << "  " << f.name << " " << f.kept << " (-" << f.removed << ")";
      if (st.dslr_used) std::cout << "  DSLR colour on " << st.dslr.seen << ", hidden " << st.dslr.hidden;
      std::cout << "\n";
    }
    for (const auto& st : s.stations) {
      const auto& ob = st.observability;
      std::cout << "station " << st.station_id << " registration: ";
      if (!ob.computed) {
        std::cout << "not observed";
      } else {
        std::cout << (ob.determined ? "determined" : "NOT determined") << ", smallest information " << ob.min_eigen_ratio << " of the largest ("
                  << ob.Describe() << ")";
      }
      if (st.drift.computed)
        std::cout << "; refined vs calibration " << st.drift.refined_vs_given.rotation_deg << " deg, "
                  << st.drift.refined_vs_given.translation_m * 1e3 << " mm" << (st.drift.warning ? " DRIFT" : "");
      std::cout << "\n";
    }
    for (const auto& d : s.drift_warnings) std::cout << "WARNING: " << d << "\n";
    for (const auto& p : s.pairs)
      std::cout << "pair " << p.target_station << "<-" << p.source_station << ": " << p.icp.BriefReport() << "; fitness " << p.before.fitness
                << " -> " << p.after.fitness << "\n";
    std::cout << s.BriefReport() << "\n"
              << "wrote " << out_dir << "/fused.ply\n";
  }
  return 0;
}
