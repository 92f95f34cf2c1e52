// hair-fuse: the fusion stage on its own (thesis §3.2, §3.3.2).
//   hair-fuse session --session DIR --calibration rig.yaml --out DIR [--background auto|face|volume|none]
//             [--drift-warn-deg 0.5 --drift-warn-mm 5] [--determined-ratio 0.05] [--json]
//   hair-fuse align --source A.pcd --target B.ply [--init T] [--json]
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/core/logging.h"
#include "common/io/rig_calibration.h"
#include "server/export/point_cloud_file.h"
#include "server/fusion/fuse.h"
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

int Align(const std::string& source_path, const std::string& target_path, const std::string& init_arg, const fusion::IcpOptions& icp, int normal_k) {
  auto source = hair::ReadPointCloudFile(source_path);
  if (!source.ok()) return Fail(source.status());
  auto target = hair::ReadPointCloudFile(target_path);
  if (!target.ok()) return Fail(target.status());
  hair::RigidTransform init;
  if (!init_arg.empty()) {
    auto t = ParseInit(init_arg);
    if (!t.ok()) return Fail(t.status());
    init = *t;
  }
  // Normals from the file where it has them, else from the k nearest points.
  auto has_normals = [](const hair::PointCloud& c) {
    if (c.normals.size() != c.size()) return false;
    for (const auto& n : c.normals)
      if (!n.allFinite() || n.squaredNorm() < 0.5f) return false;
    return true;
  };
  hair::PointCloud src = has_normals(*source) ? *source : fusion::WithNormals(*source, normal_k);
  hair::PointCloud tgt = has_normals(*target) ? *target : fusion::WithNormals(*target, normal_k);
  auto r = fusion::AlignPointToPlane(icp, src, tgt, init);
  if (!r.ok()) return Fail(r.status());
  const auto score = fusion::EvaluateOverlap(src, tgt, r->target_from_source, icp.max_correspondence_m);
  const auto& s = r->summary;
  if (g_json) {
    hair::tools::PrintJson(json{{"ok", s.termination != hair::Termination::kFailed},
                                {"source", source_path},
                                {"target", target_path},
                                {"source_points", src.size()},
                                {"target_points", tgt.size()},
                                {"target_from_source", MatrixJson(r->target_from_source.Matrix())},
                                {"rotation_deg", r->target_from_source.RotationAngleDeg()},
                                {"fitness", score.fitness},
                                {"rmse_mm", score.rmse_m * 1e3},
                                {"max_correspondence_m", icp.max_correspondence_m},
                                {"termination", hair::TerminationName(s.termination)},
                                {"message", s.message},
                                {"iterations", s.iterations},
                                {"point_to_plane_rmse_mm", s.rmse_m * 1e3},
                                {"time_s", s.time_s}});
  } else {
    const Eigen::Matrix4d m = r->target_from_source.Matrix();
    std::cout << "target_from_source:\n"
              << m << "\n"
              << "rotation " << r->target_from_source.RotationAngleDeg() << " deg; fitness " << score.fitness << ", RMSE " << score.rmse_m * 1e3
              << " mm within " << icp.max_correspondence_m * 1e3 << " mm\n"
              << s.BriefReport() << "\n";
  }
  return s.termination == hair::Termination::kFailed ? 2 : 0;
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
  ses->add_flag("--icp-symmetric", fo.icp.symmetric, "ICP along the mean of both points' normals (symmetric point-to-plane)");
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

  auto* al = app.add_subcommand("align", "point-to-plane ICP of two PCD/PLY clouds; prints the transform, fitness and RMSE");
  std::string source_path, target_path, init_arg;
  fusion::IcpOptions icp;
  icp.source_voxel_m = 0;
  int normal_k = 10;
  al->add_option("--source", source_path, "the cloud to move, .pcd or .ply")->required();
  al->add_option("--target", target_path, "the cloud that stays, .pcd or .ply")->required();
  al->add_option("--init", init_arg, "initial target_from_source: a file with a row-major 4x4 matrix, or its 16 numbers (default: identity)");
  al->add_option("--max-distance", icp.max_correspondence_m, "final correspondence distance, metres; fitness and RMSE count pairs within it")
      ->check(CLI::Range(1e-5, 10.0));
  al->add_option("--start-distance", icp.initial_correspondence_m, "correspondence distance of the first iteration, metres")
      ->check(CLI::Range(1e-5, 10.0));
  al->add_option("--voxel", icp.source_voxel_m, "thin the source to one point per voxel of this side, metres (0 = every point)")
      ->check(CLI::Range(0.0, 1.0));
  al->add_option("--max-iterations", icp.max_iterations, "Gauss-Newton steps at most")->check(CLI::Range(1, 10000));
  al->add_option("--normal-neighbours", normal_k, "neighbours for normals when a cloud has none")->check(CLI::Range(3, 200));
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-fuse", log_level);

  if (*al) {
    if (icp.initial_correspondence_m < icp.max_correspondence_m) icp.initial_correspondence_m = icp.max_correspondence_m;
    return Align(source_path, target_path, init_arg, icp, normal_k);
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
