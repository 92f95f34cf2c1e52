// hair-eval: every accuracy figure of DESIGN §7, measured against the simulator's truth/. The
// command line, and the scores of clouds, strands, skulls and roots; the scores of rigs are in
// hair_eval_rig.cc, those of photos and masks in hair_eval_photos.cc.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/core/logging.h"
#include "common/core/units.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "common/io/strand_visibility.h"
#include "common/io/strands_json.h"
#include "server/calib/dslr_map.h"
#include "server/eval/annotation_synth.h"
#include "server/eval/calibration_error.h"
#include "server/eval/connection_accuracy.h"
#include "server/eval/dslr_mapping.h"
#include "server/eval/mask_metrics.h"
#include "server/eval/realism.h"
#include "server/eval/root_metrics.h"
#include "server/eval/skull_error.h"
#include "server/eval/strand_metrics.h"
#include "server/eval/surface_distance.h"
#include "server/eval/visible_strands.h"
#include "server/pipeline/accuracy_session.h"
#include "server/pipeline/calibration_inputs.h"
#include "server/pipeline/truth_scores.h"
#include "server/tools/hair_eval.h"
#include "server/tools/tool_output.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace hair::tools::eval_cli {

bool g_json = false;

int Fail(const hair::Status& s) { return hair::tools::ReportFailure("hair-eval", s, g_json, 2); }

void Print(const json& j, const std::string& brief) { hair::tools::PrintResult(g_json, j, brief); }

}  // namespace hair::tools::eval_cli

namespace {

using hair::tools::eval_cli::Fail;
using hair::tools::eval_cli::g_json;
using hair::tools::eval_cli::Print;

// observed_only: strands.json's strands without their extrapolated root part (extrapolated_root_m).
hair::Result<std::vector<hair::Strand>> LoadStrands(const fs::path& p, const std::string& stage, double scale, bool observed_only = false) {
  if (p.extension() == ".json") {
    HAIR_ASSIGN_OR_RETURN(hair::StrandSet set, hair::ReadStrandsJson(p));
    if (set.stages.empty()) return hair::DataLoss(p.string() + ": holds no stage");
    const std::vector<hair::StrandRecord>* recs = stage.empty() ? &set.stages.back().second : set.Stage(stage);
    if (!recs) return hair::NotFound(p.string() + ": no stage named '" + stage + "'");
    std::vector<hair::Strand> out;
    for (const auto& r : *recs) {
      hair::Strand s = observed_only ? hair::eval::DropRootArc(r.strand, r.extrapolated_root_m) : r.strand;
      if (!s.points.empty()) out.push_back(std::move(s));
    }
    return out;
  }
  if (observed_only)
    return hair::InvalidArgument(p.string() + ": --observed-only needs a strands.json estimate (a .hair file does not mark extrapolated points)");
  return hair::ReadStrandFile(p, float(scale));
}

// The rigid move from a calibration's rig frame into the truth's (truth/rig.yaml beside the
// session's truth folder), through station 1; identity without a calibration.
hair::Result<hair::RigidTransform> TruthFromEstimate(const std::string& calib_path, const fs::path& session_truth) {
  if (calib_path.empty()) return hair::RigidTransform{};
  return hair::pipeline::TruthFromEstimate(calib_path, hair::pipeline::TruthRigOf(session_truth));
}

int Cloud(const std::string& cloud_path, const std::string& truth_dir, const std::string& calib_path) {
  auto ply = hair::ReadPly(cloud_path);
  if (!ply.ok()) return Fail(ply.status());
  // The true solid surfaces: the head, and the body (or a wig's stand) where the truth has one.
  auto scene = hair::pipeline::LoadTrueScene(truth_dir);
  if (!scene.ok()) return Fail(scene.status());
  hair::PointCloud cloud = ply->cloud;
  // The cloud is in the calibration's rig frame; move it into the truth's through station 1.
  auto truth_from_est = TruthFromEstimate(calib_path, truth_dir);
  if (!truth_from_est.ok()) return Fail(truth_from_est.status());
  hair::pipeline::MoveCloud(*truth_from_est, &cloud);
  auto r = hair::eval::DistanceToSurface({}, cloud, scene->surface);
  if (!r.ok()) return Fail(r.status());
  json j{{"ok", true}, {"metric", "cloud_to_surface"}, {"cloud", cloud_path}, {"truth", truth_dir}};
  j.update(hair::pipeline::CloudScoreJson(r->summary));
  j["surfaces"] = scene->parts;
  Print(j, r->summary.BriefReport());
  return 0;
}

// The estimate against the true strands and, with `visible_dir` (truth/<session>), also against
// the true points visible from at least one station (visibility.json): each strand's visible runs.
int Strands(const std::string& est_path, std::string truth_path, const std::string& visible_dir, const std::string& stage, double est_scale,
            double truth_scale, const std::string& calib_path, bool observed_only) {
  if (truth_path.empty() && visible_dir.empty()) return Fail(hair::InvalidArgument("strands needs --truth, --visible or both"));
  if (truth_path.empty()) truth_path = (fs::path(visible_dir) / "strands.hair").string();
  auto est = LoadStrands(est_path, stage, est_scale, observed_only);
  if (!est.ok()) return Fail(est.status());
  auto t = TruthFromEstimate(calib_path, fs::path(truth_path).parent_path());
  if (!t.ok()) return Fail(t.status());
  hair::pipeline::MoveStrands(*t, &*est);
  auto truth = LoadStrands(truth_path, "", truth_scale);
  if (!truth.ok()) return Fail(truth.status());
  auto r = hair::pipeline::ScoreStrands(*est, *truth, visible_dir.empty() ? fs::path() : fs::path(visible_dir) / "visibility.json");
  if (!r.ok()) return Fail(r.status());
  json j{{"ok", true}, {"metric", "strands"}, {"estimate", est_path}, {"truth", truth_path}, {"observed_only", observed_only}};
  j.update(hair::pipeline::StrandMetricsJson(r->all));
  if (r->visible) {
    json visible = hair::pipeline::StrandMetricsJson(*r->visible);
    visible["truth"] = visible_dir;
    visible["stations"] = r->stations;
    visible["true_points"] = r->truth_points;
    visible["visible_points"] = r->visible_points;
    visible["lone_visible_points"] = r->lone_visible_points;
    j["all"] = hair::pipeline::StrandMetricsJson(r->all);
    j["visible"] = visible;
  }
  Print(j, r->BriefReport());
  return 0;
}

// Emulated manual annotations (thesis §4.3's manual path): per station ~30 true strands with long
// visible runs, projected into the DSLR photo, clicked every spacing px with a hand's noise. The
// file is the strand annotation file, with "truth" naming each annotation's true strand.
int Annotate(const std::string& truth_dir, const std::string& calib_path, const std::string& out, const hair::eval::AnnotationSynthOptions& o) {
  auto rig = hair::ReadRigCalibration(calib_path);
  if (!rig.ok()) return Fail(rig.status());
  auto strands = hair::ReadStrandFile(fs::path(truth_dir) / "strands.hair");
  if (!strands.ok()) return Fail(strands.status());
  auto vis = hair::ReadStrandVisibility(fs::path(truth_dir) / "visibility.json");
  if (!vis.ok()) return Fail(vis.status());
  std::vector<int> clump;
  const fs::path meta = fs::path(truth_dir) / "strands_meta.json";
  if (fs::exists(meta)) {
    auto text = hair::ReadFileText(meta);
    if (!text.ok()) return Fail(text.status());
    const json mj = json::parse(*text, nullptr, false);
    if (mj.is_object() && mj.contains("clump") && mj["clump"].is_array())
      for (const auto& c : mj["clump"]) clump.push_back(c.is_number_integer() ? c.get<int>() : -1);
    if (clump.size() != strands->size()) clump.clear();
  }
  fs::path td = fs::path(truth_dir);
  if (td.filename().empty()) td = td.parent_path();
  auto r = hair::eval::SynthesizeAnnotations(o, *rig, *strands, *vis, clump, td.filename().string());
  if (!r.ok()) return Fail(r.status());
  json sources = json::array();
  for (const auto& s : r->sources)
    sources.push_back(
        {{"station", s.station}, {"id", s.id}, {"true_strand", s.true_strand}, {"first_point", s.first_point}, {"last_point", s.last_point}});
  json file = json::parse(hair::StrandAnnotationsToJson(r->annotations));
  file["truth"] = {{"generator", "hair-eval annotate"},
                   {"truth", truth_dir},
                   {"calibration", calib_path},
                   {"per_view", o.per_view},
                   {"noise_px", o.noise_px},
                   {"spacing_px", o.spacing_px},
                   {"min_length_px", o.min_length_px},
                   {"seed", o.seed},
                   {"clumps", !clump.empty()},
                   {"strands", sources}};
  if (auto w = hair::WriteFileAtomic(out, file.dump()); !w.ok()) return Fail(w);
  if (auto back = hair::ReadStrandAnnotations(out); !back.ok()) return Fail(back.status().WithContext("reading back what was written"));
  json views = json::array();
  int total = 0;
  for (const auto& v : r->summary.views) {
    views.push_back({{"station", v.station},
                     {"candidates", v.candidates},
                     {"annotated", v.annotated},
                     {"clumps", v.clumps},
                     {"median_length_px", v.median_length_px},
                     {"separation_px", v.separation_px}});
    total += v.annotated;
  }
  Print(json{{"ok", true},
             {"out", out},
             {"termination", hair::TerminationName(r->summary.termination)},
             {"message", r->summary.message},
             {"strands", total},
             {"views", views}},
        r->summary.BriefReport() + "\nwrote " + out);
  return 0;
}

// The thesis's piecewise-linear DSLR map, built per station from the calibration view whose
// board covers most of the Kinect RGB image, against the projective model of the estimate, on
// the true head and hair points of a hair session.
int DslrMap(const std::vector<std::string>& session_dirs, const std::string& est_path, const std::string& truth_dir, const std::string& board_s,
            double square_m, uint64_t seed) {
  auto est = hair::ReadRigCalibration(est_path);
  if (!est.ok()) return Fail(est.status());
  auto truth = hair::ReadRigCalibration(fs::path(truth_dir).parent_path() / "rig.yaml");
  if (!truth.ok()) return Fail(truth.status().WithContext("the truth's rig.yaml beside " + truth_dir));
  auto board = hair::calib::BoardSpec::Parse(board_s, square_m);
  if (!board.ok()) return Fail(board.status());
  auto dirs = hair::pipeline::CalibrationSessions(session_dirs);
  if (!dirs.ok()) return Fail(dirs.status());
  auto obs = hair::pipeline::LoadRigObservations(*dirs, *board);
  if (!obs.ok()) return Fail(obs.status());
  std::map<int, hair::calib::PiecewiseLinearMap> maps;
  std::map<int, std::string> map_view;
  for (auto& [id, cams] : obs->views) {
    std::map<std::string, const hair::calib::BoardView*> dslr;
    for (const auto& v : cams["dslr"])
      if (v.found) dslr[v.name] = &v;
    double best_area = 0;
    for (const auto& v : cams["kinect_rgb"]) {
      if (!v.found || !dslr.count(v.name)) continue;
      const auto& c = v.corners;
      const Eigen::Vector2d d1 = c.back() - c.front(), d2 = c[size_t(board->cols) - 1] - c[c.size() - size_t(board->cols)];
      const double area = 0.5 * std::abs(d1.x() * d2.y() - d1.y() * d2.x());
      if (area <= best_area) continue;
      auto m = hair::calib::PiecewiseLinearMap::Build(v.corners, dslr[v.name]->corners);
      if (!m.ok()) continue;
      best_area = area;
      maps.insert_or_assign(id, std::move(m).value());
      map_view[id] = v.name;
    }
    if (!maps.count(id))
      return Fail(hair::FailedPrecondition("station " + std::to_string(id) + ": no board seen by both its Kinect RGB and its DSLR"));
  }
  std::map<int, std::function<Eigen::Vector2d(const Eigen::Vector2d&)>> pl;
  for (const auto& [id, m] : maps) pl[id] = [&m = maps.at(id)](const Eigen::Vector2d& p) { return m.Map(p); };
  std::map<std::string, std::vector<Eigen::Vector3d>> sets;
  auto head = hair::ReadPly(fs::path(truth_dir) / "head.ply");
  if (!head.ok()) return Fail(head.status());
  for (const auto& v : head->cloud.points) sets["head"].push_back(v.cast<double>());
  auto strands = hair::ReadStrandFile(fs::path(truth_dir) / "strands.hair");
  if (!strands.ok()) return Fail(strands.status());
  for (const auto& st : *strands)
    for (size_t i = 0; i < st.points.size(); i += 4) sets["hair"].emplace_back(st.points[i][0], st.points[i][1], st.points[i][2]);
  hair::eval::DslrMappingOptions o;
  o.seed = seed;
  auto r = hair::eval::EvaluateDslrMapping(o, *est, *truth, pl, sets);
  if (!r.ok()) return Fail(r.status());
  json rows = json::array();
  std::string brief =
      "DSLR pixel error against the truth (median / RMS / p95 px); piecewise-linear from the true RGB pixel, projective from the depth reading\n";
  auto js = [](const hair::eval::DslrErrorStats& s) {
    return json{{"points", s.points}, {"median_px", s.median_px}, {"rms_px", s.rms_px}, {"p95_px", s.p95_px}};
  };
  char line[256];
  for (const auto& e : *r) {
    rows.push_back({{"station", e.station_id},
                    {"points", e.points},
                    {"map_view", map_view[e.station_id]},
                    {"triangles", maps.at(e.station_id).triangles()},
                    {"piecewise_linear", js(e.piecewise_linear)},
                    {"projective", js(e.projective)}});
    std::snprintf(line, sizeof line, "station %d %-4s %6d points: piecewise-linear %.2f / %.2f / %.2f, projective %.2f / %.2f / %.2f\n", e.station_id,
                  e.points.c_str(), e.projective.points, e.piecewise_linear.median_px, e.piecewise_linear.rms_px, e.piecewise_linear.p95_px,
                  e.projective.median_px, e.projective.rms_px, e.projective.p95_px);
    brief += line;
  }
  Print(json{{"ok", true},
             {"metric", "dslr_mapping"},
             {"estimate", est_path},
             {"truth", truth_dir},
             {"depth_noise_per_m2", o.depth_noise_per_m2},
             {"stations", rows}},
        brief);
  return 0;
}

// hair-eval skull: hair-strands' skull.json against the truth's head (scene.json's head ellipsoid).
int Roots(const std::string& est_path, const std::string& truth_dir, const std::string& stage, const std::string& calib_path, bool observed_only) {
  auto head = hair::pipeline::LoadTruthHead(truth_dir);
  if (!head.ok()) return Fail(head.status());
  auto est = LoadStrands(est_path, stage, 1.0, observed_only);
  if (!est.ok()) return Fail(est.status());
  auto t = TruthFromEstimate(calib_path, truth_dir);
  if (!t.ok()) return Fail(t.status());
  hair::pipeline::MoveStrands(*t, &*est);
  auto truth = LoadStrands(fs::path(truth_dir) / "strands.hair", "", 1.0);
  if (!truth.ok()) return Fail(truth.status());
  auto r = hair::eval::ScoreRoots({}, *est, *truth, *head);
  if (!r.ok()) return Fail(r.status());
  const hair::eval::RootMetricsSummary& s = r->summary;
  // The signed distances binned, mm (outside > 0).
  const std::vector<double> edges{-1e9, -10, -5, -2, 2, 5, 10, 20, 40, 1e9};
  json bins = json::array();
  for (size_t b = 0; b + 1 < edges.size(); ++b) {
    size_t n = 0;
    for (double d : r->distance_m) n += d * 1e3 >= edges[b] && d * 1e3 < edges[b + 1];
    bins.push_back({{"from_mm", edges[b] < -1e8 ? json(nullptr) : json(edges[b])},
                    {"to_mm", edges[b + 1] > 1e8 ? json(nullptr) : json(edges[b + 1])},
                    {"roots", n}});
  }
  json pct = json::object();
  for (size_t i = 0; i < s.percentiles.size(); ++i) pct["p" + std::to_string(s.percentiles[i])] = s.distance_percentiles_mm[i];
  // The same roots against the true head mesh itself (head.ply, without the body: the simulator's
  // roots lie on the mesh; its ellipsoid is a fit to the cranium), unsigned.
  auto head_ply = hair::ReadPly(fs::path(truth_dir) / "head.ply");
  if (!head_ply.ok()) return Fail(head_ply.status());
  hair::eval::TrueSurface head_mesh;
  head_mesh.mesh.vertices = head_ply->cloud.points;
  head_mesh.mesh.triangles = head_ply->triangles;
  hair::PointCloud roots;
  for (const auto& st : *est)
    if (st.points.size() >= 2) roots.points.emplace_back(st.points[0][0], st.points[0][1], st.points[0][2]);
  auto mesh = hair::eval::DistanceToSurface({}, roots, head_mesh);
  if (!mesh.ok()) return Fail(mesh.status());
  std::vector<float> md = mesh->distance_m;
  std::sort(md.begin(), md.end());
  json mesh_pct = json::object();
  for (int q : s.percentiles) mesh_pct["p" + std::to_string(q)] = md.empty() ? 0.0 : 1e3 * md[size_t(q / 100.0 * double(md.size() - 1) + 0.5)];
  auto share_within = [&](double m) {
    return md.empty() ? 0.0 : double(std::upper_bound(md.begin(), md.end(), float(m)) - md.begin()) / double(md.size());
  };
  const double n = s.strands ? double(s.strands) : 1.0;
  json j{{"ok", true},
         {"metric", "roots"},
         {"estimate", est_path},
         {"truth", truth_dir},
         {"observed_only", observed_only},
         {"strands", s.strands},
         {"distance_mm", pct},
         {"mesh_distance_mm", mesh_pct},
         {"on_mesh_2mm_share", share_within(0.002)},
         {"on_mesh_5mm_share", share_within(0.005)},
         {"on_mesh_10mm_share", share_within(0.010)},
         {"histogram", bins},
         {"on_scalp", s.on_scalp},
         {"on_scalp_share", double(s.on_scalp) / n},
         {"within_5mm_share", double(s.within_5mm) / n},
         {"within_10mm_share", double(s.within_10mm) / n},
         {"within_20mm_share", double(s.within_20mm) / n},
         {"inside_share", double(s.inside) / n},
         {"matched", s.matched},
         {"true_roots", s.true_roots},
         {"true_root_share", double(s.true_roots) / n},
         {"median_root_arc_mm", s.median_root_arc_mm},
         {"reversed", s.reversed},
         {"tip_at_true_root", s.tip_at_true_root},
         {"truth_root_p95_abs_mm", s.truth_root_p95_abs_mm}};
  Print(j, s.BriefReport());
  return 0;
}

int Skull(const std::string& skull_path, const std::string& truth_dir, const std::string& calib_path) {
  auto truth = hair::pipeline::LoadTruthHead(truth_dir);
  if (!truth.ok()) return Fail(truth.status());
  auto truth_from_est = TruthFromEstimate(calib_path, truth_dir);
  if (!truth_from_est.ok()) return Fail(truth_from_est.status());
  auto scores = hair::pipeline::ScoreSkullFile(skull_path, *truth, *truth_from_est);
  if (!scores.ok()) return Fail(scores.status());
  json out{{"ok", true}, {"metric", "skull"}, {"skull", skull_path}, {"truth", truth_dir}};
  out.update(hair::pipeline::SkullScoresJson(*scores, *truth));
  std::string brief = "skull against the true head (centre error, radius error, mm):";
  char part[120];
  for (const auto& s : *scores) {
    std::snprintf(part, sizeof part, " %s %.2f / %.2f;", s.fit.c_str(), s.error.centre_error_m * 1e3, s.error.radius_error_m * 1e3);
    brief += part;
  }
  Print(out, brief);
  return 0;
}

// hair-eval connections: the connection analysis of a reconstruction (strands.json's "lifted"
// pieces and connections.json) against the true strands.
int Connections(const std::string& recon_dir, const std::string& truth_dir, const std::string& calib_path) {
  auto truth = hair::ReadStrandFile(fs::path(truth_dir) / "strands.hair");
  if (!truth.ok()) return Fail(truth.status());
  auto truth_from_est = TruthFromEstimate(calib_path, truth_dir);
  if (!truth_from_est.ok()) return Fail(truth_from_est.status());
  auto r = hair::pipeline::ScoreConnections(recon_dir, *truth, *truth_from_est);
  if (!r.ok()) return Fail(r.status());
  json j{{"ok", true}, {"metric", "connections"}};
  j.update(hair::pipeline::ConnectionScoresJson(*r));
  Print(j, r->BriefReport());
  return 0;
}

// hair-eval accuracy: every figure at once (the accuracy stage), into DIR/accuracy.json.
int Accuracy(const std::string& recon_dir, const std::string& truth_dir, std::string calib_path, const std::string& truth_rig, bool no_cloud) {
  hair::pipeline::AccuracyOptions o;
  o.truth_dir = truth_dir;
  o.truth_rig = truth_rig;
  o.cloud = !no_cloud;
  if (calib_path.empty()) calib_path = (fs::path(recon_dir) / "rig-fused.yaml").string();
  auto r = hair::pipeline::RunAccuracySession(o, calib_path, recon_dir);
  if (!r.ok()) return Fail(r.status());
  json j = json::parse(hair::pipeline::AccuracySummaryJson(*r));
  j["ok"] = true;
  j["out"] = (fs::path(recon_dir) / "accuracy.json").string();
  Print(j, r->summary.BriefReport() + "\nwrote " + j["out"].get<std::string>());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-eval: accuracy against the simulator's ground truth"};
  app.require_subcommand(1);
  app.fallthrough();  // --json may come before or after the subcommand
  app.add_flag("--json", g_json, "print one JSON object");
  std::string est, truth, cloud, calib, stage;
  int reference = 1;
  double est_scale = 1.0, truth_scale = 1.0;
  auto* c = app.add_subcommand("calibration", "per-station rotation and translation error of a rig calibration");
  c->add_option("--estimate", est, "rig calibration to score (YAML)")->required()->check(CLI::ExistingFile);
  c->add_option("--truth", truth, "the simulator's truth/rig.yaml")->required()->check(CLI::ExistingFile);
  c->add_option("--reference", reference, "station that fixes the common frame");
  std::string fusion_json;
  c->add_option("--fusion", fusion_json,
                "hair-fuse's fusion.json for this estimate: also each station's error with the move along its weakest direction taken out")
      ->check(CLI::ExistingFile);
  auto* p = app.add_subcommand("cloud", "distance from a cloud (PLY) to the true head and hair surface");
  p->add_option("--cloud", cloud, "reconstructed cloud, PLY")->required()->check(CLI::ExistingFile);
  p->add_option("--truth", truth, "truth folder of the session (truth/<session>)")->required()->check(CLI::ExistingDirectory);
  p->add_option("--calibration", calib, "rig calibration whose frame the cloud is in (default: the truth's frame)")->check(CLI::ExistingFile);
  auto* s = app.add_subcommand("strands", "oriented-point precision, recall and F1 at (2 mm, 20°), (3 mm, 30°), (4 mm, 40°)");
  s->add_option("--estimate", est, "strands to score: .hair, .data or strands.json")->required()->check(CLI::ExistingFile);
  std::string visible;
  s->add_option("--truth", truth, "true strands: truth/<session>/strands.hair (default with --visible: its strands.hair)")->check(CLI::ExistingFile);
  s->add_option("--visible", visible, "also score against the true points visible from a station: truth/<session> with visibility.json")
      ->check(CLI::ExistingDirectory);
  s->add_option("--stage", stage, "strands.json stage to score (default: the last)");
  s->add_option("--estimate-scale", est_scale, "units of a .hair/.data estimate in metres (0.001 for mm)");
  s->add_option("--truth-scale", truth_scale, "units of a .hair/.data truth in metres");
  auto* d = app.add_subcommand("dslr-map", "DSLR registration off the board plane: the thesis's piecewise-linear map against the projective model");
  std::vector<std::string> sessions;
  std::string board = "9x6";
  double square = 0.04;
  uint64_t seed = 1;
  d->add_option("--sessions", sessions, "calibration sessions, or folders of them, to build the piecewise-linear maps from")
      ->required()
      ->expected(1, -1);
  d->add_option("--estimate", est, "rig calibration whose projective DSLR model to score (YAML)")->required()->check(CLI::ExistingFile);
  d->add_option("--truth", truth, "truth folder of a hair session of the same rig (truth/<session>)")->required()->check(CLI::ExistingDirectory);
  d->add_option("--board", board, "chessboard inner corners, COLSxROWS");
  d->add_option("--square", square, "chessboard square side, metres");
  d->add_option("--seed", seed, "seed of the simulated depth noise");
  auto* pr = app.add_subcommand("perturb-rig", "a copy of a rig calibration with every station but the reference moved by a known amount");
  std::string perturb_out;
  double perturb_deg = 1.0, perturb_mm = 10.0;
  pr->add_option("--rig", est, "rig calibration to perturb (YAML)")->required()->check(CLI::ExistingFile);
  pr->add_option("--out", perturb_out, "where to write the perturbed copy")->required();
  pr->add_option("--rotation-deg", perturb_deg, "rotation of each station about a random axis, degrees")->check(CLI::Range(0.0, 45.0));
  pr->add_option("--translation-mm", perturb_mm, "shift of each station in a random direction, millimetres")->check(CLI::Range(0.0, 500.0));
  pr->add_option("--reference", reference, "station left where it is");
  pr->add_option("--seed", seed, "seed of the axes and directions");
  auto* re = app.add_subcommand("realism", "issue 12's hair-photo statistics per station on the true DSLR hair mask, or of one photo");
  std::string re_session, re_image, re_mask, re_style;
  bool re_check = false;
  auto* re_s = re->add_option("--session", re_session, "simulated hair session folder")->check(CLI::ExistingDirectory);
  auto* re_t =
      re->add_option("--truth", truth, "its truth folder (truth/<session>), holding station-N/hair_mask_dslr.png")->check(CLI::ExistingDirectory);
  auto* re_i = re->add_option("--image", re_image, "instead: one photo (JPEG or PNG)")->check(CLI::ExistingFile);
  auto* re_m = re->add_option("--mask", re_mask, "the photo's hair mask (PNG or PBM, white = hair)")->check(CLI::ExistingFile);
  re_s->needs(re_t);
  re_t->needs(re_s);
  re_i->needs(re_m);
  re_m->needs(re_i);
  re_s->excludes(re_i);
  re->add_option("--style", re_style, "hair style whose targets to report (default: truth/<session>/scene.json's)")
      ->check(CLI::IsMember({"straight", "wavy", "curly"}));
  re->add_flag("--check", re_check, "exit 1 when a target is missed (on the median over stations)");
  auto* ma = app.add_subcommand("mask", "IoU, precision and recall of a hair mask against the true mask");
  std::string ma_mask, ma_truth;
  ma->add_option("--mask", ma_mask, "the mask to score (PNG or PBM, non-zero = hair)")->required()->check(CLI::ExistingFile);
  ma->add_option("--truth", ma_truth, "the true mask, the same size (e.g. truth/<session>/station-N/hair_mask_dslr.png)")
      ->required()
      ->check(CLI::ExistingFile);
  auto* an = app.add_subcommand("annotate", "emulated manual strand annotations on the DSLR photos, from the truth");
  std::string an_out;
  hair::eval::AnnotationSynthOptions an_o;
  an->add_option("--truth", truth, "truth folder of a hair session (truth/<session>: strands.hair, visibility.json)")
      ->required()
      ->check(CLI::ExistingDirectory);
  an->add_option("--calibration", calib, "rig calibration to project with (the truth's truth/rig.yaml)")->required()->check(CLI::ExistingFile);
  an->add_option("--out", an_out, "strand annotation file to write (JSON)")->required();
  an->add_option("--per-view", an_o.per_view, "strands per station")->check(CLI::Range(1, 10000));
  an->add_option("--noise-px", an_o.noise_px, "Gaussian noise on each control point, pixels")->check(CLI::Range(0.0, 100.0));
  an->add_option("--spacing-px", an_o.spacing_px, "control-point spacing along the strand, pixels")->check(CLI::Range(1.0, 10000.0));
  an->add_option("--min-length-px", an_o.min_length_px, "shortest visible run to annotate, pixels")->check(CLI::Range(0.0, 100000.0));
  an->add_option("--seed", an_o.seed, "seed of the picks and the noise");
  bool observed_only = false;
  s->add_flag("--observed-only", observed_only, "a strands.json estimate without each strand's extrapolated root part (extrapolated_root_m)");
  auto* ro = app.add_subcommand("roots", "where strands start: roots against the true scalp and the true strands' roots");
  ro->add_option("--estimate", est, "strands to score: .hair, .data or strands.json (root first)")->required()->check(CLI::ExistingFile);
  ro->add_option("--truth", truth, "truth folder of the session (truth/<session>: scene.json, strands.hair)")
      ->required()
      ->check(CLI::ExistingDirectory);
  ro->add_option("--stage", stage, "strands.json stage to score (default: the last)");
  ro->add_flag("--observed-only", observed_only, "a strands.json estimate's roots where the observed part starts (extrapolated_root_m cut off)");
  auto* sk = app.add_subcommand("skull", "hair-strands' skull.json (thesis, robust, scalp, ellipsoid) against the true head");
  std::string sk_path;
  sk->add_option("--skull", sk_path, "skull.json of a reconstruction")->required()->check(CLI::ExistingFile);
  sk->add_option("--truth", truth, "truth folder of the session (truth/<session>, with scene.json)")->required()->check(CLI::ExistingDirectory);
  auto* co = app.add_subcommand("connections", "the connection analysis' right and missed shares against the true strands");
  std::string co_dir;
  co->add_option("--reconstruction", co_dir, "hair-strands run's output (strands.json, connections.json)")->required()->check(CLI::ExistingDirectory);
  co->add_option("--truth", truth, "truth folder of the session (truth/<session>, with strands.hair)")->required()->check(CLI::ExistingDirectory);
  auto* ac = app.add_subcommand("accuracy", "every figure of a reconstruction folder against the truth, into DIR/accuracy.json");
  std::string ac_dir, ac_truth_rig;
  bool ac_no_cloud = false;
  ac->add_option("--reconstruction", ac_dir, "reconstruction folder (fused.ply, strands.hair, strands.json, mask-N.png, render_station-N.png, ...)")
      ->required()
      ->check(CLI::ExistingDirectory);
  ac->add_option("--truth", truth, "truth folder of the session (truth/<session>)")->required()->check(CLI::ExistingDirectory);
  ac->add_option("--truth-rig", ac_truth_rig, "the truth's rig calibration (default: truth/rig.yaml beside the truth folder)")
      ->check(CLI::ExistingFile);
  ac->add_flag("--no-cloud", ac_no_cloud, "skip the fused cloud's distance to the true surface (the slowest figure)");
  ac->add_option("--calibration", calib, "rig calibration the reconstruction is in (default: DIR/rig-fused.yaml)")->check(CLI::ExistingFile);
  for (CLI::App* cmd : {sk, co, s, ro})
    cmd->add_option("--calibration", calib, "rig calibration whose frame the estimate is in (default: the truth's frame)")->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-eval", g_json ? "warn" : "info");
  if (*ma) return hair::tools::eval_cli::MaskScoreCommand(ma_mask, ma_truth);
  if (*ac) return Accuracy(ac_dir, truth, calib, ac_truth_rig, ac_no_cloud);
  if (*sk) return Skull(sk_path, truth, calib);
  if (*ro) return Roots(est, truth, stage, calib, observed_only);
  if (*co) return Connections(co_dir, truth, calib);
  if (*re) {
    if (re_session.empty() && re_image.empty()) return Fail(hair::InvalidArgument("realism needs --session and --truth, or --image and --mask"));
    return hair::tools::eval_cli::Realism(re_session, truth, re_image, re_mask, re_style, re_check);
  }
  if (*pr) return hair::tools::eval_cli::PerturbRig(est, perturb_out, reference, perturb_deg, perturb_mm, seed);
  if (*d) return DslrMap(sessions, est, truth, board, square, seed);
  if (*c) return hair::tools::eval_cli::Calibration(est, truth, reference, fusion_json);
  if (*p) return Cloud(cloud, truth, calib);
  if (*an) return Annotate(truth, calib, an_out, an_o);
  return Strands(est, truth, visible, stage, est_scale, truth_scale, calib, observed_only);
}
