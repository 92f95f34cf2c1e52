// hair-calibrate: camera calibration from chessboard images (thesis §3.1, §3.3).
//   hair-calibrate intrinsics --images GLOB... --board 9x6 --square 0.04 [--fix-aspect] [--json]
//   hair-calibrate stereo --left GLOB... --right GLOB... --board 9x6 --square 0.04 [--json]
//   hair-calibrate rig --sessions DIR... --out rig.yaml [--board 9x6 --square 0.04] [--json]
#include <glob.h>
#include <CLI/CLI.hpp>

#include <spdlog/spdlog.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/core/clock.h"
#include "common/core/logging.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/io/rig_calibration.h"
#include "server/calib/board_views.h"
#include "server/calib/intrinsics.h"
#include "server/calib/rig.h"
#include "server/pipeline/calibration_inputs.h"
#include "server/tools/tool_output.h"

using nlohmann::json;
namespace calib = hair::calib;

namespace {

bool g_json = false;

int Fail(const hair::Status& s) { return hair::tools::ReportFailure("hair-calibrate", s, g_json); }

// A stage that ended without converging fails the command, as an error naming why.
int FailUnconverged(const hair::StageSummary& s, const std::string& context = "") {
  const hair::Status st = hair::FailedPrecondition(s.message);
  return Fail(context.empty() ? st : st.WithContext(context));
}

// Each argument is a file or a glob pattern (quoted, so that the shell leaves it); sorted.
hair::Result<std::vector<std::string>> Expand(const std::vector<std::string>& patterns, const std::string& what) {
  std::vector<std::string> files;
  for (const auto& p : patterns) {
    glob_t g{};
    int rc = glob(p.c_str(), 0, nullptr, &g);
    if (rc == 0)
      for (size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
    globfree(&g);
    if (rc == GLOB_NOMATCH) return hair::NotFound(what + ": '" + p + "' matches no file");
    if (rc != 0) return hair::IoError(what + ": cannot expand '" + p + "'");
  }
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  return files;
}

json IntrinsicsJson(const hair::Intrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"distortion", k.distortion}};
}

json ViewsJson(const std::vector<calib::ViewReport>& views) {
  json a = json::array();
  for (const auto& v : views)
    a.push_back({{"view", v.name}, {"used", v.used}, {"corners", v.corners}, {"rms_px", v.rms_px}, {"dropped_because", v.dropped_because}});
  return a;
}

json DroppedPairsJson(const std::vector<calib::ViewReport>& dropped) {
  json a = json::array();
  for (const auto& v : dropped)
    a.push_back({{"pair", v.name}, {"rms_px", v.rms_px}, {"own_rms_px", v.own_rms_px}, {"dropped_because", v.dropped_because}});
  return a;
}

void PrintViews(const std::vector<calib::ViewReport>& views) {
  std::printf("%-6s %8s %9s  %s\n", "used", "corners", "RMS px", "view");
  for (const auto& v : views)
    std::printf("%-6s %8d %9.3f  %s%s%s\n", v.used ? "yes" : "NO", v.corners, v.rms_px, v.name.c_str(), v.dropped_because.empty() ? "" : "  -- ",
                v.dropped_because.c_str());
}

void PrintIntrinsics(const char* title, const calib::IntrinsicsResult& r) {
  const auto& k = r.intrinsics;
  std::printf("%s: %dx%d\n", title, k.width, k.height);
  std::printf("  K = [%.3f 0 %.3f; 0 %.3f %.3f; 0 0 1]\n", k.fx, k.cx, k.fy, k.cy);
  std::printf("  distortion (k1 k2 p1 p2 k3) = %.6f %.6f %.6f %.6f %.6f\n", k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3],
              k.distortion[4]);
  std::printf("  RMS %.4f px over %zu of %zu views\n", r.summary.rms_px, r.used_names.size(), r.views.size());
}

struct Flags {
  std::string board_s = "9x6";
  double square_m = 0.04;
  bool fix_aspect = false, fit_k3 = false;
  std::vector<std::string> images, left, right, left_calib, right_calib;
  std::vector<std::string> session_dirs;
  std::string out_path, methods_dir;
  bool no_refine = false;
  std::vector<double> offset_start{5, 4};
};

std::vector<calib::BoardView> DetectBoards(const calib::BoardSpec& board, const std::vector<std::string>& files) {
  std::vector<calib::BoardView> v;
  for (const auto& file : files) v.push_back(hair::pipeline::DetectBoardInFile(file, board));
  return v;
}

// hair-calibrate rig: the whole rig from calibration sessions.
int RunRig(const Flags& f, const calib::BoardSpec& board, const calib::IntrinsicsOptions& io) {
  auto dirs = hair::pipeline::CalibrationSessions(f.session_dirs);
  if (!dirs.ok()) return Fail(dirs.status());
  hair::Stopwatch watch;
  auto obs = hair::pipeline::LoadRigObservations(*dirs, board);
  if (!obs.ok()) return Fail(obs.status());
  const double detect_s = watch.ElapsedS();
  watch.Restart();
  calib::RigCalibrationOptions ro;
  ro.board = board;
  ro.intrinsics = io;
  ro.refine = !f.no_refine;
  ro.ir_to_depth_offset_x_px = f.offset_start[0];
  ro.ir_to_depth_offset_y_px = f.offset_start[1];
  auto r = calib::CalibrateRig(ro, *obs);
  if (!r.ok()) return Fail(r.status());
  if (!r->report.converged()) return FailUnconverged(r->report);
  const double solve_s = watch.ElapsedS();
  r->rig.created_utc = hair::UtcIso8601(hair::WallClockNs());
  for (auto& [m, rig_m] : r->methods) rig_m.created_utc = r->rig.created_utc;
  if (hair::Status st = hair::WriteRigCalibration(f.out_path, r->rig); !st.ok()) return Fail(st);
  json methods = json::object();
  if (!f.methods_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(f.methods_dir, ec);
    for (const auto& [m, rig_m] : r->methods) {
      const std::string path = (std::filesystem::path(f.methods_dir) / ("rig-" + m + ".yaml")).string();
      if (hair::Status st = hair::WriteRigCalibration(path, rig_m); !st.ok()) return Fail(st);
      methods[m] = path;
    }
  }
  const auto& rep = r->report;
  if (g_json) {
    json cams = json::array(), pairs = json::array();
    for (const auto& c : rep.cameras)
      cams.push_back({{"station", c.station_id}, {"camera", c.camera}, {"views", c.views}, {"used", c.used}, {"rms_px", c.rms_px}, {"note", c.note}});
    for (const auto& p : rep.pairs)
      pairs.push_back({{"from", p.from},
                       {"to", p.to},
                       {"boards_seen_by_both", p.boards_seen_by_both},
                       {"rms_px", p.rms_px},
                       {"pairs_dropped", p.pairs_dropped},
                       {"boards_lifted", p.boards_lifted},
                       {"correspondence_rms_mm", p.correspondence_rms_mm},
                       {"corners_dropped", p.corners_dropped},
                       {"note", p.note}});
    hair::tools::PrintJson(json{{"ok", true},
                                {"out", f.out_path},
                                {"sessions", dirs->size()},
                                {"cameras", cams},
                                {"pairs", pairs},
                                {"dropped_views", ViewsJson(rep.dropped)},
                                {"steps", rep.steps},
                                {"residuals", r->rig.residuals},
                                {"detect_s", detect_s},
                                {"calibrate_s", solve_s},
                                {"methods", methods},
                                {"loop_closure_rotation_deg", r->rig.loop_closure_rotation_deg},
                                {"loop_closure_translation_mm", r->rig.loop_closure_translation_mm}});
  } else {
    std::printf("%zu calibration sessions: boards found in %.1f s, calibrated in %.1f s\n%s", dirs->size(), detect_s, solve_s,
                rep.BriefReport().c_str());
    for (const auto& s : rep.steps) std::printf("- %s\n", s.c_str());
    std::printf("%zu views dropped (--json lists them with the reasons)\nwrote %s\n", rep.dropped.size(), f.out_path.c_str());
  }
  return 0;
}

// hair-calibrate intrinsics: one camera's K and distortion.
int RunIntrinsics(const Flags& f, const calib::BoardSpec& board, const calib::IntrinsicsOptions& io) {
  auto files = Expand(f.images, "--images");
  if (!files.ok()) return Fail(files.status());
  auto r = calib::CalibrateIntrinsics(io, DetectBoards(board, *files), board);
  if (!r.ok()) return Fail(r.status());
  if (!r->summary.converged()) return FailUnconverged(r->summary);
  if (g_json) {
    hair::tools::PrintJson(
        {{"ok", true}, {"intrinsics", IntrinsicsJson(r->intrinsics)}, {"rms_px", r->summary.rms_px}, {"views", ViewsJson(r->views)}});
  } else {
    PrintIntrinsics("camera", *r);
    PrintViews(r->views);
  }
  return 0;
}

// hair-calibrate stereo: the extrinsic between two cameras.
int RunStereo(const Flags& f, const calib::BoardSpec& board, const calib::IntrinsicsOptions& io) {
  auto lf = Expand(f.left, "--left");
  if (!lf.ok()) return Fail(lf.status());
  auto rf = Expand(f.right, "--right");
  if (!rf.ok()) return Fail(rf.status());
  if (lf->size() != rf->size())
    return Fail(hair::InvalidArgument(std::to_string(lf->size()) + " left images and " + std::to_string(rf->size()) +
                                      " right images; stereo pairs them in sorted order, one right image per left image"));
  std::vector<calib::BoardView> lv = DetectBoards(board, *lf), rv = DetectBoards(board, *rf);
  // Each camera's intrinsics from its pair views, or from the larger sets given for them.
  auto intrinsics_of = [&](const std::vector<std::string>& extra, const std::vector<calib::BoardView>& pair_views,
                           const char* what) -> hair::Result<calib::IntrinsicsResult> {
    if (extra.empty()) return calib::CalibrateIntrinsics(io, pair_views, board);
    HAIR_ASSIGN_OR_RETURN(std::vector<std::string> files, Expand(extra, what));
    return calib::CalibrateIntrinsics(io, DetectBoards(board, files), board);
  };
  auto lk = intrinsics_of(f.left_calib, lv, "--left-intrinsics-images");
  if (!lk.ok()) return Fail(lk.status().WithContext("left camera"));
  if (!lk->summary.converged()) return FailUnconverged(lk->summary, "left camera");
  auto rk = intrinsics_of(f.right_calib, rv, "--right-intrinsics-images");
  if (!rk.ok()) return Fail(rk.status().WithContext("right camera"));
  if (!rk->summary.converged()) return FailUnconverged(rk->summary, "right camera");
  for (size_t i = 0; i < lv.size(); ++i) lv[i].name = rv[i].name = "pair " + std::to_string(i + 1) + ": " + (*lf)[i] + " | " + (*rf)[i];
  auto s = calib::CalibrateStereo(calib::StereoOptions{}, lv, rv, lk->intrinsics, rk->intrinsics, board);
  if (!s.ok()) return Fail(s.status());
  for (const auto& d : s->dropped) spdlog::warn("stereo: dropped {}: {}", d.name, d.dropped_because);
  if (!s->summary.converged()) return FailUnconverged(s->summary);
  const Eigen::Matrix3d R = s->right_from_left.rotation.toRotationMatrix();
  const Eigen::Vector3d& T = s->right_from_left.translation;
  const double angle_deg = hair::RadToDeg(Eigen::AngleAxisd(s->right_from_left.rotation).angle());
  if (g_json) {
    json rj = json::array();
    for (int i = 0; i < 3; ++i) rj.push_back({R(i, 0), R(i, 1), R(i, 2)});
    hair::tools::PrintJson(json{{"ok", true},
                                {"R", rj},
                                {"T_m", {T.x(), T.y(), T.z()}},
                                {"rotation_deg", angle_deg},
                                {"baseline_m", s->summary.baseline_m},
                                {"rms_px", s->summary.rms_px},
                                {"pairs", s->summary.pairs},
                                {"own_rms_px", s->summary.own_rms_px},
                                {"dropped_pairs", DroppedPairsJson(s->dropped)},
                                {"left_intrinsics", IntrinsicsJson(lk->intrinsics)},
                                {"right_intrinsics", IntrinsicsJson(rk->intrinsics)},
                                {"left_rms_px", lk->summary.rms_px},
                                {"right_rms_px", rk->summary.rms_px},
                                {"views", ViewsJson(s->views)}});
  } else {
    PrintIntrinsics("left camera", *lk);
    PrintIntrinsics("right camera", *rk);
    std::printf("right_from_left:\n  R = [%.6f %.6f %.6f; %.6f %.6f %.6f; %.6f %.6f %.6f]  (%.3f deg)\n", R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                R(1, 2), R(2, 0), R(2, 1), R(2, 2), angle_deg);
    std::printf("  T = [%.5f %.5f %.5f] m, baseline %.2f mm\n  stereo RMS %.4f px over %d pairs\n", T.x(), T.y(), T.z(), s->summary.baseline_m * 1e3,
                s->summary.rms_px, s->summary.pairs);
    PrintViews(s->views);
    std::printf("%zu pairs dropped because their corners disagree%s\n", s->dropped.size(), s->dropped.empty() ? "" : ":");
    for (const auto& d : s->dropped) std::printf("  %s: %s\n", d.name.c_str(), d.dropped_because.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-calibrate: camera intrinsics and extrinsics from chessboard images"};
  app.require_subcommand(1);
  Flags f;
  app.add_flag("--json", g_json, "print one JSON object");
  auto add_board = [&](CLI::App* c) {
    c->add_option("--board", f.board_s, "chessboard inner corners, COLSxROWS");
    c->add_option("--square", f.square_m, "chessboard square side, metres");
  };
  auto* intr = app.add_subcommand("intrinsics", "one camera's K, distortion and RMS from chessboard photos (Zhang's method)");
  intr->add_option("--images", f.images, "image files or quoted glob patterns")->required()->expected(1, -1);
  intr->add_flag("--fix-aspect", f.fix_aspect, "keep fx = fy");
  intr->add_flag("--k3", f.fit_k3, "fit the sixth-order radial distortion term too (wide lenses)");
  add_board(intr);
  auto* stereo = app.add_subcommand("stereo", "the extrinsic between two cameras that saw the same boards (images pair in sorted order)");
  stereo->add_option("--left", f.left, "left camera's images or quoted glob patterns")->required()->expected(1, -1);
  stereo->add_option("--right", f.right, "right camera's images, one per left image")->required()->expected(1, -1);
  stereo->add_option("--left-intrinsics-images", f.left_calib, "more left-camera board images for its intrinsics (default: the --left images)")
      ->expected(1, -1);
  stereo->add_option("--right-intrinsics-images", f.right_calib, "more right-camera board images for its intrinsics (default: the --right images)")
      ->expected(1, -1);
  stereo->add_flag("--fix-aspect", f.fix_aspect, "keep fx = fy in each camera's intrinsics");
  stereo->add_flag("--k3", f.fit_k3, "fit the sixth-order radial distortion term too");
  add_board(stereo);
  auto* rig = app.add_subcommand("rig", "the whole rig from calibration sessions: intrinsics, depth->RGB, RGB->DSLR, station poses");
  rig->add_option("--sessions", f.session_dirs, "calibration session folders, or folders of sessions")->required()->expected(1, -1);
  rig->add_option("--out", f.out_path, "the rig calibration YAML to write")->required();
  rig->add_flag("--fix-aspect", f.fix_aspect, "keep fx = fy");
  rig->add_option("--methods-out", f.methods_dir,
                  "also write each pairwise method chained, unrefined: DIR/rig-plane.yaml, rig-correspondence.yaml, rig-pnp.yaml");
  rig->add_flag("--no-refine", f.no_refine, "skip the network refinement: the result is the pairwise PnP chain");
  rig->add_option("--ir-offset-start", f.offset_start, "the IR-to-depth offset the refinement starts from, x y pixels (the Kinect's 5 4)")
      ->expected(2);
  add_board(rig);
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-calibrate", "warn");

  auto board = calib::BoardSpec::Parse(f.board_s, f.square_m);
  if (!board.ok()) return Fail(board.status());
  calib::IntrinsicsOptions io;
  io.fix_aspect = f.fix_aspect;
  io.fit_k3 = f.fit_k3;
  if (*rig) return RunRig(f, *board, io);
  if (*intr) return RunIntrinsics(f, *board, io);
  return RunStereo(f, *board, io);
}
