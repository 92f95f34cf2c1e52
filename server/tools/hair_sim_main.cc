// hair-sim: renders simulated hair or calibration sessions, in the session-store format, plus truth/.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/core/clock.h"
#include "common/core/logging.h"
#include "common/core/stopwatch.h"
#include "common/io/hair_format.h"
#include "common/sim/scene.h"
#include "common/sim/sim_session.h"
#include "common/sim/sim_world.h"
#include "server/export/contact_sheet.h"
#include "server/tools/tool_output.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int Fail(const hair::Status& s, bool as_json) { return hair::tools::ReportFailure("hair-sim", s, as_json); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-sim: simulate a four-station Kinect+DSLR hair rig and write sessions with ground truth"};
  std::string out, style = "straight", hair_file, head_file, label, contact_sheet, log_level = "info";
  int strands = 3000, stations = 4, frames = 8, pair_poses = 20, intrinsic_poses = 10, threads = 0;
  uint64_t seed = 1, rig_seed = 20261213;
  double hair_scale = 0.001, length_m = 0.22, curl_m = -1, curl_period_m = -1;
  bool calibration = false, no_dslr = false, as_json = false, no_sheet = false;
  std::string board = "9x6";
  double square_m = 0.04;
  std::vector<double> hair_transform;
  app.add_option("--out", out, "output folder: sessions go to OUT/sessions, ground truth to OUT/truth");
  std::string world_file;
  int place_board = -2;
  app.add_option("--world", world_file, "the simulated world file that hairsim://...&world=FILE stations watch");
  app.add_option("--place-board", place_board,
                 "with --world: put calibration board placement K of the plan (--seed, --pair-poses, --intrinsic-poses, --board, --square) "
                 "in front of the rig, or -1 for the head of hair")
      ->check(CLI::Range(-1, 100000));
  app.add_option("--style", style, "procedural hair style: straight, wavy or curly")->check(CLI::IsMember({"straight", "wavy", "curly"}));
  app.add_option("--strands", strands, "number of procedural strands")->check(CLI::Range(1, 200000));
  app.add_option("--length", length_m, "mean strand length, metres")->check(CLI::Range(0.01, 1.0));
  app.add_option("--curl-radius", curl_m, "curl radius (curly) or wave amplitude (wavy), metres; default: the style's")->check(CLI::Range(0.0, 0.05));
  app.add_option("--curl-period", curl_period_m, "curl or wave period along the strand, metres; default: the style's")->check(CLI::Range(0.005, 0.5));
  app.add_option("--seed", seed, "seed of the hair, the noise and the board poses");
  app.add_option("--rig-seed", rig_seed, "seed of the rig's true poses and intrinsics; keep it to pair calibration and hair sessions");
  app.add_option("--hair", hair_file, "load strands from a .hair or .data file instead of growing them")->check(CLI::ExistingFile);
  app.add_option("--hair-scale", hair_scale, "units of --hair in metres (0.001 for millimetres)");
  app.add_option("--hair-transform", hair_transform,
                 "rig_from_file for --hair after scaling: 12 numbers, a row-major 3x4 [R|t] in metres; default: fit the roots to the scalp")
      ->expected(12);
  std::string scene_name = "person";
  app.add_option("--scene", scene_name, "person (a head with a face, shoulders and hair in the studio) or wig (a wig on a head form on a stand)")
      ->check(CLI::IsMember({"person", "wig"}));
  app.add_option("--head", head_file,
                 "person: head mesh (.obj, centimetres, ICT-FaceKit layout), or 'ellipsoid'; default: the ICT-FaceKit head "
                 "($HAIR_HEAD_MESH, else the installed or source copy)")
      ->check(CLI::Validator(
          [](std::string& v) { return v == "ellipsoid" || std::filesystem::is_regular_file(v) ? std::string() : "no such file: " + v; },
          "FILE|ellipsoid"));
  app.add_flag("--calibration", calibration, "write calibration sessions (boards, no head) instead of a hair session");
  app.add_option("--board", board, "calibration: chessboard inner corners, COLSxROWS")
      ->check(CLI::Validator(
          [](std::string& v) {
            int c, r;
            return std::sscanf(v.c_str(), "%dx%d", &c, &r) == 2 ? std::string() : std::string("expected COLSxROWS, e.g. 9x6");
          },
          "COLSxROWS"));
  app.add_option("--square", square_m, "calibration: chessboard square side, metres")->check(CLI::Range(0.005, 0.2));
  app.add_option("--pair-poses", pair_poses, "calibration: board poses per adjacent station pair")->check(CLI::Range(0, 500));
  app.add_option("--intrinsic-poses", intrinsic_poses, "calibration: board poses per single station")->check(CLI::Range(0, 500));
  app.add_option("--stations", stations, "number of stations")->check(CLI::Range(1, 8));
  app.add_option("--frames", frames, "depth frames averaged by the temporal filter")->check(CLI::Range(1, 255));
  app.add_option("--label", label, "session label (default: the style, or 'calib-…')");
  app.add_flag("--no-dslr", no_dslr, "skip the 4752x3168 DSLR stills");
  app.add_option("--contact-sheet", contact_sheet, "where to write the contact sheet PNG (default OUT/contact_sheet.png)");
  app.add_flag("--no-contact-sheet", no_sheet, "do not write a contact sheet");
  app.add_option("--threads", threads, "render threads (0 = one per core)")->check(CLI::Range(0, 64));
  app.add_flag("--json", as_json, "print one JSON object instead of log lines");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-sim", as_json ? "warn" : log_level);
  const hair::Stopwatch watch;

  hair::sim::RigOptions ro;
  ro.num_stations = stations;
  ro.seed = rig_seed;
  auto rig = hair::sim::MakeRig(ro);
  if (!rig.ok()) return Fail(rig.status(), as_json);

  if (!world_file.empty() || place_board != -2) {
    // Move the board in the live simulated world, as a person moves a real board.
    if (world_file.empty() || place_board == -2) return Fail(hair::InvalidArgument("--world and --place-board go together"), as_json);
    auto world = hair::sim::ReadSimWorld(world_file);
    if (!world.ok()) return Fail(world.status(), as_json);
    world->generation += 1;
    world->board = place_board;
    world->plan.seed = seed;
    world->plan.poses_per_pair = pair_poses;
    world->plan.poses_per_station = intrinsic_poses;
    std::sscanf(board.c_str(), "%dx%d", &world->plan.board.cols, &world->plan.board.rows);
    world->plan.board.square_m = square_m;
    json r{{"ok", true}, {"world", world_file}, {"generation", world->generation}, {"board", place_board}};
    if (place_board >= 0) {
      auto plan = hair::sim::PlanCalibrationBoards(*rig, world->plan);
      if (!plan.ok()) return Fail(plan.status(), as_json);
      if (size_t(place_board) >= plan->size())
        return Fail(hair::InvalidArgument("--place-board " + std::to_string(place_board) + ": the plan has placements 0.." +
                                          std::to_string(plan->size() - 1)),
                    as_json);
      const auto& p = (*plan)[size_t(place_board)];
      r["label"] = p.label;
      r["placed_for_stations"] = p.stations;
      r["placements"] = plan->size();
    }
    if (hair::Status st = hair::sim::WriteSimWorld(world_file, *world); !st.ok()) return Fail(st, as_json);
    if (as_json)
      hair::tools::PrintJson(r, -1);
    else if (place_board >= 0)
      spdlog::info("world {} generation {}: board placement {} of {} ({}) in front of the rig", world_file, world->generation, place_board,
                   r["placements"].get<size_t>(), r["label"].get<std::string>());
    else
      spdlog::info("world {} generation {}: the head of hair in front of the rig", world_file, world->generation);
    return 0;
  }
  if (out.empty()) return Fail(hair::InvalidArgument("--out is required (or --world with --place-board)"), as_json);

  hair::sim::SimCaptureOptions co;
  co.out = out;
  co.threads = threads;
  co.render.depth_frames = frames;
  co.render.dslr = !no_dslr;
  co.render.seed = seed;
  json report{{"ok", true}, {"out", out}, {"rig_truth", (fs::path(out) / "truth" / "rig.yaml").string()}, {"sessions", json::array()}};
  auto record = [&](const hair::sim::SimCaptureResult& r) {
    report["sessions"].push_back({{"session", r.session_dir.string()}, {"truth", r.truth_dir.string()}, {"seconds", r.seconds}, {"bytes", r.bytes}});
    if (!as_json) spdlog::info("wrote {} ({:.1f} MB, {:.1f} s)", r.session_dir.string(), r.bytes / 1e6, r.seconds);
  };

  if (calibration) {
    hair::sim::CalibrationPlanOptions po;
    po.poses_per_pair = pair_poses;
    po.poses_per_station = intrinsic_poses;
    po.seed = seed;
    std::sscanf(board.c_str(), "%dx%d", &po.board.cols, &po.board.rows);
    po.board.square_m = square_m;
    auto plan = hair::sim::PlanCalibrationBoards(*rig, po);
    if (!plan.ok()) return Fail(plan.status(), as_json);
    int64_t wall = hair::WallClockNs();
    co.calibration = true;
    for (size_t i = 0; i < plan->size(); ++i) {
      const auto& p = (*plan)[i];
      hair::sim::Scene scene = hair::sim::MakeStudio();
      scene.board = p.board;
      co.label = label.empty() ? p.label : label + "-" + p.label;
      co.wall_ns = wall;
      json sj{{"placed_for_stations", p.stations}, {"rig_seed", rig_seed}, {"seed", seed}};
      co.scene_json = sj.dump();
      auto r = hair::sim::WriteSimCapture(*rig, scene, co);
      if (!r.ok()) return Fail(r.status(), as_json);
      record(*r);
    }
    report["board_poses"] = plan->size();
  } else {
    hair::sim::SceneOptions so;
    auto kind = hair::sim::ParseSceneKind(scene_name);
    if (!kind.ok()) return Fail(kind.status(), as_json);
    so.kind = *kind;
    so.head_mesh = head_file;
    json sj{{"rig_seed", rig_seed}, {"seed", seed}, {"scene", scene_name}};
    if (hair_file.empty()) {
      auto st = hair::sim::ParseHairStyle(style);
      if (!st.ok()) return Fail(st.status(), as_json);
      so.hair.style = *st;
      so.hair.num_strands = strands;
      so.hair.length_m = length_m;
      if (curl_m >= 0) (*st == hair::sim::HairStyle::kWavy ? so.hair.wave_amplitude_m : so.hair.curl_radius_m) = curl_m;
      if (curl_period_m > 0) (*st == hair::sim::HairStyle::kWavy ? so.hair.wave_period_m : so.hair.curl_period_m) = curl_period_m;
      so.hair.seed = seed;
      sj["style"] = style;
    } else {
      so.hair_file = hair_file;
      so.place.scale_to_m = hair_scale;
      if (!hair_transform.empty()) {
        Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
        for (int i = 0; i < 12; ++i) m(i / 4, i % 4) = hair_transform[size_t(i)];
        Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
        if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 || r.determinant() < 0)
          return Fail(hair::InvalidArgument("--hair-transform: the 3x3 part is not a rotation (orthonormal, determinant +1)"), as_json);
        so.place.rig_from_file = hair::RigidTransform::FromMatrix(m);
      }
      sj["hair_file"] = hair_file;
    }
    if (so.kind == hair::sim::SceneKind::kPerson)
      sj["head"] = head_file == "ellipsoid" ? std::string("ellipsoid") : (head_file.empty() ? hair::sim::DefaultHeadMeshPath().string() : head_file);
    else
      sj["head"] = "head form (ellipsoid)";
    auto made = hair::sim::MakeScene(so);
    if (!made.ok()) return Fail(made.status(), as_json);
    hair::sim::Scene scene = std::move(made).value();
    if (!scene.hair) return Fail(hair::InvalidArgument("the scene has no hair"), as_json);
    co.label = label.empty() ? (hair_file.empty() ? style : "loaded") : label;
    co.scene_json = sj.dump();
    auto r = hair::sim::WriteSimCapture(*rig, scene, co);
    if (!r.ok()) return Fail(r.status(), as_json);
    record(*r);
    report["strands"] = scene.hair->strands.size();
    report["points"] = scene.hair->NumPoints();
    if (!no_sheet) {
      fs::path sheet = contact_sheet.empty() ? fs::path(out) / "contact_sheet.png" : fs::path(contact_sheet);
      auto cs = hair::WriteContactSheet(r->session_dir, sheet, {});
      if (!cs.ok()) return Fail(cs.status(), as_json);
      report["contact_sheet"] = sheet.string();
      if (!as_json) spdlog::info("contact sheet {} ({}x{})", sheet.string(), cs->width_px, cs->height_px);
    }
  }
  report["seconds"] = watch.ElapsedS();
  if (as_json)
    hair::tools::PrintJson(report);
  else
    spdlog::info("done in {:.1f} s; ground truth in {}", report["seconds"].get<double>(), (fs::path(out) / "truth").string());
  return 0;
}
