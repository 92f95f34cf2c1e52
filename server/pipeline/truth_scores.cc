#include "server/pipeline/truth_scores.h"

#include <algorithm>
#include <cstdio>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/strand_visibility.h"
#include "common/io/strands_json.h"
#include "server/eval/visible_strands.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

Result<json> ReadJsonFile(const fs::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidArgument(path.string() + ": not JSON");
  return j;
}

Result<Eigen::Vector3d> Vec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    return InvalidArgument(what + ": expected an array of 3 numbers");
  return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

}  // namespace

fs::path TruthRigOf(fs::path truth_dir) {
  if (truth_dir.filename().empty()) truth_dir = truth_dir.parent_path();  // "truth/<session>/"
  return truth_dir.parent_path() / "rig.yaml";
}

Result<RigidTransform> TruthFromEstimate(const RigCalibration& estimate, const RigCalibration& truth) {
  const auto* e1 = estimate.Station(1);
  const auto* t1 = truth.Station(1);
  if (!e1 || !t1) return InvalidArgument("both calibrations need station 1 to align their frames");
  return t1->rig_from_station * e1->rig_from_station.Inverse();
}

Result<RigidTransform> TruthFromEstimate(const fs::path& calibration, const fs::path& truth_rig) {
  HAIR_ASSIGN_OR_RETURN(RigCalibration est, ReadRigCalibration(calibration));
  auto truth = ReadRigCalibration(truth_rig);
  if (!truth.ok()) return truth.status().WithContext("the truth's rig");
  auto t = TruthFromEstimate(est, *truth);
  if (!t.ok()) return t.status().WithContext(calibration.string() + " against " + truth_rig.string());
  return t;
}

void MoveStrands(const RigidTransform& t, std::vector<Strand>* strands) {
  for (auto& s : *strands)
    for (auto& p : s.points) {
      const Eigen::Vector3d q = t * Eigen::Vector3d(p[0], p[1], p[2]);
      p = {float(q.x()), float(q.y()), float(q.z())};
    }
}

void MoveCloud(const RigidTransform& t, PointCloud* cloud) {
  for (auto& p : cloud->points) p = (t * p.cast<double>()).cast<float>();
  const Eigen::Matrix3f r = t.rotation.toRotationMatrix().cast<float>();
  for (auto& n : cloud->normals) n = r * n;
}

Result<TrueScene> LoadTrueScene(const fs::path& truth_dir) {
  TrueScene scene;
  for (const char* part : {"head", "body"}) {
    const fs::path path = truth_dir / (std::string(part) + ".ply");
    if (!fs::exists(path)) continue;
    HAIR_ASSIGN_OR_RETURN(PlyData mesh, ReadPly(path));
    const int base = int(scene.surface.mesh.vertices.size());
    scene.surface.mesh.vertices.insert(scene.surface.mesh.vertices.end(), mesh.cloud.points.begin(), mesh.cloud.points.end());
    for (const auto& t : mesh.triangles) scene.surface.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    scene.parts.push_back(part);
  }
  const fs::path strands = truth_dir / "strands.hair";
  if (fs::exists(strands)) {
    HAIR_ASSIGN_OR_RETURN(scene.surface.strands, ReadStrandFile(strands));
    scene.parts.push_back("hair");
  }
  return scene;
}

Result<eval::TruthHead> LoadTruthHead(const fs::path& truth_dir) {
  HAIR_ASSIGN_OR_RETURN(json scene, ReadJsonFile(truth_dir / "scene.json"));
  if (!scene.contains("head_centre_m") || !scene.contains("head_semi_axes_m"))
    return FailedPrecondition((truth_dir / "scene.json").string() +
                              " has no head_centre_m and head_semi_axes_m (a hair-sim that writes them is needed)");
  eval::TruthHead truth;
  HAIR_ASSIGN_OR_RETURN(truth.centre_m, Vec3(scene["head_centre_m"], "scene.json head_centre_m"));
  HAIR_ASSIGN_OR_RETURN(truth.semi_axes_m, Vec3(scene["head_semi_axes_m"], "scene.json head_semi_axes_m"));
  return truth;
}

json CloudScoreJson(const eval::SurfaceDistanceSummary& s) {
  return {{"points", s.points}, {"mean_mm", s.mean_mm}, {"rms_mm", s.rms_mm},    {"median_mm", s.p50_mm},
          {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm},   {"outliers", s.outliers}};
}

json StrandMetricsJson(const eval::StrandMetricsSummary& r) {
  json scores = json::array();
  for (const auto& s : r.scores)
    scores.push_back({{"distance_mm", s.threshold.distance_m * 1e3},
                      {"angle_deg", s.threshold.angle_deg},
                      {"precision", s.precision},
                      {"recall", s.recall},
                      {"f1", s.f1}});
  return {{"estimate_strands", r.estimate_strands},
          {"truth_strands", r.truth_strands},
          {"estimate_points", r.estimate_points},
          {"truth_points", r.truth_points},
          {"scores", scores}};
}

std::string StrandScores::BriefReport() const {
  if (!visible) return all.BriefReport();
  char line[200];
  std::snprintf(line, sizeof line, "visible from %zu stations: %zu of %zu true points (%.1f%%) in %zu runs\n", stations, visible_points, truth_points,
                100.0 * double(visible_points) / double(std::max<size_t>(truth_points, 1)), visible_runs);
  return "all:     " + all.BriefReport() + "\n" + line + "visible: " + visible->BriefReport();
}

Result<StrandScores> ScoreStrands(const std::vector<Strand>& estimate, const std::vector<Strand>& truth, const fs::path& visibility_json) {
  StrandScores out;
  HAIR_ASSIGN_OR_RETURN(out.all, eval::CompareStrands({}, estimate, truth));
  if (visibility_json.empty()) return out;
  HAIR_ASSIGN_OR_RETURN(StrandVisibility vis, ReadStrandVisibility(visibility_json));
  auto vt = eval::VisibleTruthStrands(truth, vis);
  if (!vt.ok()) return vt.status().WithContext(visibility_json.string() + " against the true strands");
  auto rv = eval::CompareStrands({}, estimate, vt->strands);
  if (!rv.ok()) return rv.status().WithContext("the visible true strands");
  out.visible = std::move(rv).value();
  out.stations = vis.size();
  out.truth_points = vt->truth_points;
  out.visible_points = vt->visible_points;
  out.lone_visible_points = vt->dropped_points;
  out.visible_runs = vt->strands.size();
  return out;
}

Result<std::vector<SkullScore>> ScoreSkullFile(const fs::path& skull_json, const eval::TruthHead& truth, const RigidTransform& truth_from_est) {
  HAIR_ASSIGN_OR_RETURN(json sk, ReadJsonFile(skull_json));
  std::vector<SkullScore> out;
  for (const char* fit : {"thesis", "robust", "scalp"}) {
    if (!sk.contains(fit)) continue;
    auto centre = Vec3(sk[fit]["centre_m"], skull_json.string() + " " + fit + ".centre_m");
    if (!centre.ok()) return centre.status();
    out.push_back({fit, eval::CompareSkullSphere(truth_from_est * *centre, sk[fit].value("radius_m", 0.0), truth)});
  }
  if (sk.contains("ellipsoid")) {
    auto centre = Vec3(sk["ellipsoid"]["centre_m"], skull_json.string() + " ellipsoid.centre_m");
    auto axes = Vec3(sk["ellipsoid"]["semi_axes_m"], skull_json.string() + " ellipsoid.semi_axes_m");
    if (!centre.ok()) return centre.status();
    if (!axes.ok()) return axes.status();
    out.push_back({"ellipsoid", eval::CompareSkullEllipsoid(truth_from_est * *centre, *axes, truth)});
  }
  if (out.empty()) return InvalidArgument(skull_json.string() + ": no fit (thesis, robust, scalp or ellipsoid)");
  return out;
}

json SkullScoresJson(const std::vector<SkullScore>& scores, const eval::TruthHead& truth) {
  json out{{"truth_radius_m", truth.radius_m()}};
  for (const auto& s : scores) {
    json j{{"centre_error_mm", s.error.centre_error_m * 1e3}, {"radius_error_mm", s.error.radius_error_m * 1e3}};
    if (s.fit == "ellipsoid") j["axes_error_mm"] = {s.error.axes_error_m.x() * 1e3, s.error.axes_error_m.y() * 1e3, s.error.axes_error_m.z() * 1e3};
    out[s.fit] = j;
  }
  return out;
}

std::string ConnectionScores::BriefReport() const {
  std::string brief;
  for (const auto& [station, acc] : views) brief += "station " + std::to_string(station) + ": " + acc.BriefReport() + "\n";
  char tail[200];
  std::snprintf(tail, sizeof tail, "all views: %zu connections made, %.3f right; %zu should be made, %.3f missed", made, right_share, should,
                missed_share);
  return brief + tail;
}

Result<ConnectionScores> ScoreConnections(const fs::path& recon_dir, const std::vector<Strand>& truth, const RigidTransform& truth_from_est) {
  HAIR_ASSIGN_OR_RETURN(StrandSet set, ReadStrandsJson(recon_dir / "strands.json"));
  const auto* lifted = set.Stage("lifted");
  if (!lifted) return InvalidArgument((recon_dir / "strands.json").string() + " has no \"lifted\" stage");
  HAIR_ASSIGN_OR_RETURN(json cj, ReadJsonFile(recon_dir / "connections.json"));
  if (!cj.contains("views") || !cj["views"].is_array())
    return InvalidArgument((recon_dir / "connections.json").string() + ": expected a \"views\" array");
  ConnectionScores out;
  for (const json& v : cj["views"]) {
    const int station = v.value("station", 0);
    std::vector<Strand> pieces;
    for (const auto& r : *lifted)
      if (r.view == station) pieces.push_back(r.strand);
    MoveStrands(truth_from_est, &pieces);
    std::vector<std::pair<int, int>> pairs;
    if (v.contains("connections"))
      for (const json& c : v["connections"]) pairs.emplace_back(c.value("from", -1), c.value("to", -1));
    auto acc = eval::MeasureConnectionAccuracy(eval::ConnectionAccuracyOptions{}, pieces, pairs, truth);
    if (!acc.ok()) return acc.status().WithContext("station " + std::to_string(station));
    out.made += acc->made;
    out.right += acc->right;
    out.should += acc->should;
    out.missed += acc->missed;
    out.views.emplace_back(station, std::move(acc).value());
  }
  out.right_share = out.made ? double(out.right) / double(out.made) : 0;
  out.missed_share = out.should ? double(out.missed) / double(out.should) : 0;
  return out;
}

json ConnectionScoresJson(const ConnectionScores& s) {
  json views = json::array();
  for (const auto& [station, acc] : s.views)
    views.push_back({{"station", station},
                     {"pieces", acc.pieces},
                     {"pieces_assigned", acc.pieces_assigned},
                     {"made", acc.made},
                     {"right", acc.right},
                     {"should", acc.should},
                     {"missed", acc.missed},
                     {"right_share", acc.right_share},
                     {"missed_share", acc.missed_share}});
  return {{"views", views},
          {"made", s.made},
          {"right", s.right},
          {"should", s.should},
          {"missed", s.missed},
          {"right_share", s.right_share},
          {"missed_share", s.missed_share}};
}

Result<eval::MaskScore> ScoreMaskFiles(const fs::path& mask_path, const fs::path& truth_path, int* width, int* height) {
  auto read = [](const fs::path& path, int* w, int* h) -> Result<std::vector<uint8_t>> {
    HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
    auto gray = DecodeGray(bytes, w, h);
    if (!gray.ok()) return gray.status().WithContext(path.string());
    return gray;
  };
  int mw = 0, mh = 0, tw = 0, th = 0;
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> mask, read(mask_path, &mw, &mh));
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> truth, read(truth_path, &tw, &th));
  auto s = eval::ScoreMask(mask, mw, mh, truth, tw, th);
  if (!s.ok()) return s.status().WithContext(mask_path.string() + " against " + truth_path.string());
  if (width) *width = mw;
  if (height) *height = mh;
  return s;
}

json MaskScoreJson(const eval::MaskScore& s) {
  return {{"iou", s.iou},
          {"precision", s.precision},
          {"recall", s.recall},
          {"mask_pixels", s.mask_pixels},
          {"truth_pixels", s.truth_pixels},
          {"true_positive", s.true_positive}};
}

}  // namespace hair::pipeline
