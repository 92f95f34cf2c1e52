#include "server/pipeline/accuracy_session.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "common/codec/image_codec.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/strands_json.h"
#include "server/eval/root_metrics.h"
#include "server/export/render_images.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Status AccuracyOptions::Validate() const {
  if (truth_dir.empty()) return InvalidArgument("AccuracyOptions.truth_dir is empty; expected hair-sim's truth/<session> folder");
  if (render_threshold < 1 || render_threshold > 255)
    return InvalidArgument("AccuracyOptions.render_threshold is " + std::to_string(render_threshold) + "; expected 1..255");
  return Status::Ok();
}

std::string AccuracySummary::BriefReport() const {
  std::string s = StageSummary::BriefReport();
  char part[200];
  if (cloud) {
    std::snprintf(part, sizeof part, "; cloud %.2f mm mean, %.2f mm p95", cloud->mean_mm, cloud->p95_mm);
    s += part;
  }
  for (const auto& k : skull)
    if (k.fit == "ellipsoid" ||
        (k.fit == "scalp" && std::none_of(skull.begin(), skull.end(), [](const SkullScore& x) { return x.fit == "ellipsoid"; }))) {
      std::snprintf(part, sizeof part, "; skull %s centre %.1f mm, radius %+.1f mm", k.fit.c_str(), k.error.centre_error_m * 1e3,
                    k.error.radius_error_m * 1e3);
      s += part;
    }
  if (strands && !strands->all.scores.empty()) {
    const auto& a = strands->all.scores.back();
    std::snprintf(part, sizeof part, "; strands at (%.0f mm, %.0f°) P %.3f R %.3f", a.threshold.distance_m * 1e3, a.threshold.angle_deg, a.precision,
                  a.recall);
    s += part;
    if (strands->visible && !strands->visible->scores.empty()) {
      std::snprintf(part, sizeof part, ", visible R %.3f F1 %.3f", strands->visible->scores.back().recall, strands->visible->scores.back().f1);
      s += part;
    }
    if (observed_strands && !observed_strands->all.scores.empty()) {
      std::snprintf(part, sizeof part, ", without the extrapolated roots P %.3f", observed_strands->all.scores.back().precision);
      s += part;
    }
  }
  if (!masks.empty()) {
    s += "; mask IoU";
    for (const auto& m : masks) {
      std::snprintf(part, sizeof part, " %d:%.3f", m.station_id, m.score.iou);
      s += part;
    }
  }
  if (!renders.empty()) {
    s += "; render IoU";
    for (const auto& m : renders) {
      std::snprintf(part, sizeof part, " %d:%.3f", m.station_id, m.score.iou);
      s += part;
    }
  }
  if (connections) {
    std::snprintf(part, sizeof part, "; connections %zu made, %.3f right, %.3f missed", connections->made, connections->right_share,
                  connections->missed_share);
    s += part;
  }
  if (!missing.empty()) s += "; " + std::to_string(missing.size()) + " inputs missing";
  return s;
}

namespace {

// The truth's station-<n> folders, by station id.
std::vector<int> TruthStations(const fs::path& truth_dir) {
  std::vector<int> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(truth_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || name.rfind("station-", 0) != 0) continue;
    try {
      ids.push_back(std::stoi(name.substr(8)));
    } catch (...) {
    }
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

Result<std::vector<Strand>> LoadEstimate(const fs::path& recon_dir, const std::string& stage, std::string* source) {
  if (stage.empty()) {
    *source = "strands.hair";
    return ReadStrandFile(recon_dir / "strands.hair");
  }
  *source = "strands.json:" + stage;
  HAIR_ASSIGN_OR_RETURN(StrandSet set, ReadStrandsJson(recon_dir / "strands.json"));
  const auto* recs = set.Stage(stage);
  if (!recs) return NotFound((recon_dir / "strands.json").string() + ": no stage named '" + stage + "'");
  std::vector<Strand> out;
  for (const auto& r : *recs) out.push_back(r.strand);
  return out;
}

// strands.json's final strands, each without the root part the roots stage extrapolated.
nlohmann::json StrandScoresJson(const StrandScores& sc, const std::string& source) {
  nlohmann::json st{{"estimate", source}, {"all", StrandMetricsJson(sc.all)}};
  if (sc.visible) {
    nlohmann::json v = StrandMetricsJson(*sc.visible);
    v["stations"] = sc.stations;
    v["true_points"] = sc.truth_points;
    v["visible_points"] = sc.visible_points;
    v["lone_visible_points"] = sc.lone_visible_points;
    st["visible"] = v;
  }
  return st;
}

Result<std::vector<Strand>> LoadObservedStrands(const fs::path& recon_dir) {
  HAIR_ASSIGN_OR_RETURN(StrandSet set, ReadStrandsJson(recon_dir / "strands.json"));
  if (set.stages.empty()) return DataLoss((recon_dir / "strands.json").string() + ": holds no stage");
  std::vector<Strand> out;
  for (const auto& r : set.stages.back().second) {
    Strand s = eval::DropRootArc(r.strand, r.extrapolated_root_m);
    if (!s.points.empty()) out.push_back(std::move(s));
  }
  return out;
}

Status Step(const StageProgress& progress, double fraction, const std::string& step) {
  if (!ReportProgress(progress, fraction, step)) return Cancelled("the accuracy stage was cancelled at: " + step);
  return Status::Ok();
}

Result<AccuracyResult> Score(const AccuracyOptions& o, const fs::path& calibration, const fs::path& dir, const StageProgress& progress) {
  AccuracyResult result;
  AccuracySummary& s = result.summary;
  if (!fs::is_directory(o.truth_dir)) return NotFound(o.truth_dir.string() + ": no such truth folder (expected hair-sim's truth/<session>)");
  if (!fs::is_directory(dir)) return NotFound(dir.string() + ": no such reconstruction folder");
  const fs::path truth_rig = o.truth_rig.empty() ? TruthRigOf(o.truth_dir) : o.truth_rig;
  if (!fs::exists(truth_rig)) return NotFound(truth_rig.string() + ": the truth's rig calibration is missing");
  if (!fs::exists(o.truth_dir / "strands.hair")) return NotFound((o.truth_dir / "strands.hair").string() + ": the true strands are missing");
  HAIR_RETURN_IF_ERROR(Step(progress, 0.0, "aligning the calibration with the truth"));
  HAIR_ASSIGN_OR_RETURN(RigidTransform truth_from_est, TruthFromEstimate(calibration, truth_rig));

  Stopwatch sw;
  auto lap = [&](const char* what) {
    s.times_s.emplace_back(what, sw.ElapsedS());
    sw.Restart();
  };
  HAIR_RETURN_IF_ERROR(Step(progress, 0.05, "loading the truth"));
  auto scene = LoadTrueScene(o.truth_dir);
  if (!scene.ok()) return scene.status().WithContext("the truth folder " + o.truth_dir.string());
  const std::vector<Strand>& truth = scene->surface.strands;
  lap("truth");

  if (o.cloud && fs::exists(dir / "fused.ply")) {
    HAIR_RETURN_IF_ERROR(Step(progress, 0.15, "the fused cloud against the true surface"));
    HAIR_ASSIGN_OR_RETURN(PlyData ply, ReadPly(dir / "fused.ply"));
    MoveCloud(truth_from_est, &ply.cloud);
    HAIR_ASSIGN_OR_RETURN(eval::SurfaceDistanceResult d, eval::DistanceToSurface({}, ply.cloud, scene->surface));
    s.cloud = d.summary;
    s.cloud_surfaces = scene->parts;
    lap("cloud");
  } else if (o.cloud) {
    s.missing.push_back("fused.ply (no cloud-to-surface distance)");
  }

  HAIR_RETURN_IF_ERROR(Step(progress, 0.45, "the skull against the true head"));
  if (fs::exists(dir / "skull.json")) {
    HAIR_ASSIGN_OR_RETURN(eval::TruthHead head, LoadTruthHead(o.truth_dir));
    HAIR_ASSIGN_OR_RETURN(s.skull, ScoreSkullFile(dir / "skull.json", head, truth_from_est));
    s.truth_radius_m = head.radius_m();
  } else {
    s.missing.push_back("skull.json (no skull error)");
  }
  lap("skull");

  HAIR_RETURN_IF_ERROR(Step(progress, 0.5, "the strands against the true strands"));
  {
    auto est = LoadEstimate(dir, o.strands_stage, &s.strands_source);
    if (!est.ok()) return est.status().WithContext("the reconstruction's strands");
    MoveStrands(truth_from_est, &*est);
    fs::path vis;
    if (o.visible) {
      vis = o.truth_dir / "visibility.json";
      if (!fs::exists(vis)) {
        s.missing.push_back("visibility.json in the truth (strands scored against all true points only)");
        vis.clear();
      }
    }
    HAIR_ASSIGN_OR_RETURN(s.strands, ScoreStrands(*est, truth, vis));
    if (fs::exists(dir / "strands.json")) {
      HAIR_ASSIGN_OR_RETURN(std::vector<Strand> observed, LoadObservedStrands(dir));
      MoveStrands(truth_from_est, &observed);
      HAIR_ASSIGN_OR_RETURN(s.observed_strands, ScoreStrands(observed, truth, vis));
    } else {
      s.missing.push_back("strands.json (strands not scored without their extrapolated roots)");
    }
  }
  lap("strands");

  HAIR_RETURN_IF_ERROR(Step(progress, 0.75, "the connection analysis"));
  if (fs::exists(dir / "strands.json") && fs::exists(dir / "connections.json")) {
    HAIR_ASSIGN_OR_RETURN(s.connections, ScoreConnections(dir, truth, truth_from_est));
  } else {
    s.missing.push_back("strands.json or connections.json (no connection accuracy)");
  }
  lap("connections");

  const std::vector<int> stations = TruthStations(o.truth_dir);
  for (size_t i = 0; i < stations.size(); ++i) {
    const int id = stations[i];
    const std::string n = std::to_string(id);
    HAIR_RETURN_IF_ERROR(Step(progress, 0.85 + 0.15 * double(i) / double(stations.size()), "masks of station " + n));
    const fs::path true_mask = o.truth_dir / ("station-" + n) / "hair_mask_dslr.png";
    if (!fs::exists(true_mask)) {
      s.missing.push_back("station-" + n + "/hair_mask_dslr.png in the truth (no mask scores for station " + n + ")");
      continue;
    }
    int tw = 0, th = 0;
    HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> tbytes, ReadFileBytes(true_mask));
    auto tmask = DecodeGray(tbytes, &tw, &th);
    if (!tmask.ok()) return tmask.status().WithContext(true_mask.string());
    const fs::path mask = dir / ("mask-" + n + ".png");
    if (fs::exists(mask)) {
      int mw = 0, mh = 0;
      HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> mbytes, ReadFileBytes(mask));
      auto m = DecodeGray(mbytes, &mw, &mh);
      if (!m.ok()) return m.status().WithContext(mask.string());
      auto score = eval::ScoreMask(*m, mw, mh, *tmask, tw, th);
      if (!score.ok()) return score.status().WithContext(mask.string() + " against " + true_mask.string());
      s.masks.push_back({id, *score});
    } else {
      s.missing.push_back("mask-" + n + ".png");
    }
    // The render's hair: its silhouette pass (render_silhouette-N.png), else the beauty render's
    // alpha; scored at the render's size against the true mask brought to it, as the render stage
    // scores it against mask-N.png.
    fs::path render = dir / ("render_silhouette-" + n + ".png");
    if (!fs::exists(render)) render = dir / ("render_station-" + n + ".png");
    if (fs::exists(render)) {
      auto sil = ReadAlphaMask(render, o.render_threshold);
      if (!sil.ok()) return sil.status().WithContext("the render of station " + n);
      HAIR_ASSIGN_OR_RETURN(GrayMask t, ReadMaskResized(true_mask, sil->width, sil->height));
      auto score = eval::ScoreMask(sil->data, t.data, sil->width, sil->height);
      if (!score.ok()) return score.status().WithContext(render.string() + " against " + true_mask.string());
      s.renders.push_back({id, *score});
    } else {
      s.missing.push_back("render_station-" + n + ".png (no render IoU for station " + n + ")");
    }
  }
  if (stations.empty()) s.missing.push_back("station-N folders in the truth (no mask scores)");
  lap("masks");
  return result;
}

json ViewScoresJson(const std::vector<ViewMaskScore>& v) {
  json out = json::array();
  for (const auto& m : v) {
    json j{{"station", m.station_id}};
    j.update(MaskScoreJson(m.score));
    out.push_back(j);
  }
  return out;
}

}  // namespace

Result<AccuracyResult> RunAccuracySession(const AccuracyOptions& options, const fs::path& calibration, const fs::path& recon_dir,
                                          const StageProgress& progress) {
  HAIR_RETURN_IF_ERROR(options.Validate());
  Stopwatch sw;
  HAIR_ASSIGN_OR_RETURN(AccuracyResult result, Score(options, calibration, recon_dir, progress));
  AccuracySummary& s = result.summary;
  s.termination = Termination::kConverged;
  s.message =
      s.missing.empty() ? "every figure was measured" : "measured what the folder holds; " + std::to_string(s.missing.size()) + " inputs missing";
  s.time_s = sw.ElapsedS();
  nlohmann::json j = json::parse(AccuracySummaryJson(result));
  j["truth"] = options.truth_dir.string();
  j["calibration"] = calibration.string();
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(recon_dir / "accuracy.json", j.dump(2) + "\n"));
  HAIR_RETURN_IF_ERROR(Step(progress, 1.0, "accuracy.json written"));
  return result;
}

std::string AccuracySummaryJson(const AccuracyResult& result) {
  const AccuracySummary& s = result.summary;
  json j{{"termination", TerminationName(s.termination)}, {"message", s.message}, {"time_s", s.time_s}, {"summary", s.BriefReport()}};
  if (s.cloud) {
    json c = CloudScoreJson(*s.cloud);
    c["surfaces"] = s.cloud_surfaces;
    j["cloud"] = c;
  }
  if (!s.skull.empty()) {
    eval::TruthHead head;
    json k = SkullScoresJson(s.skull, head);
    k["truth_radius_m"] = s.truth_radius_m;
    j["skull"] = k;
  }
  if (s.strands) j["strands"] = StrandScoresJson(*s.strands, s.strands_source);
  if (s.observed_strands) j["strands_observed"] = StrandScoresJson(*s.observed_strands, "strands.json:final without the extrapolated roots");
  j["masks"] = ViewScoresJson(s.masks);
  j["renders"] = ViewScoresJson(s.renders);
  if (s.connections) j["connections"] = ConnectionScoresJson(*s.connections);
  j["missing"] = s.missing;
  json times = json::object();
  for (const auto& [what, t] : s.times_s) times[what] = t;
  j["times_s"] = times;
  return j.dump(2);
}

}  // namespace hair::pipeline
