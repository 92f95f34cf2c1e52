// hair-eval's scores of rig calibrations: each station's pose against the truth (and, with
// hair-fuse's fusion.json, along the directions the data determines), and perturb-rig, a rig moved
// by a known amount for testing how far fusion's refinement brings it back.
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <utility>

#include "common/core/units.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "server/eval/calibration_error.h"
#include "server/fusion/fuse.h"
#include "server/tools/hair_eval.h"

using nlohmann::json;

namespace hair::tools::eval_cli {
namespace {

// A station's observability as fusion.json writes it (server/pipeline's fusion report).
Result<fusion::StationObservability> ReadObservability(const json& st, const std::string& where) {
  fusion::StationObservability ob;
  if (!st.contains("observability") || !st["observability"].is_object()) return ob;  // not computed
  const json& o = st["observability"];
  try {
    ob.determined = o.at("determined").get<bool>();
    ob.size_m = o.at("size_m").get<double>();
    const auto c = o.at("centroid_rig_m").get<std::vector<double>>();
    const auto t = o.at("weakest_twist").get<std::vector<double>>();
    if (c.size() != 3 || t.size() != 6) return InvalidArgument(where + ": centroid_rig_m needs 3 numbers and weakest_twist 6");
    ob.centroid_rig = Eigen::Vector3d(c[0], c[1], c[2]);
    for (int k = 0; k < 6; ++k) ob.weakest_twist[k] = t[size_t(k)];
  } catch (const json::exception& e) {
    return InvalidArgument(where + ": " + e.what() + " (expected determined, size_m, centroid_rig_m and weakest_twist)");
  }
  ob.computed = true;
  return ob;
}

// Each station's pose error after its refined pose's move along its weakest direction (fusion.json's
// weakest_twist) is taken out: what the data determines. A determined station keeps its whole error.
// The estimate's rig frame is mapped onto the truth's through the reference station, the twist with it.
Result<std::pair<json, std::string>> DeterminedErrors(const std::string& fusion_json, const RigCalibration& est, const RigCalibration& truth,
                                                      int reference) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(fusion_json));
  const json f = json::parse(text, nullptr, false);
  if (!f.is_object() || !f.contains("stations") || !f["stations"].is_array())
    return InvalidArgument(fusion_json + ": not a fusion.json (expected an object with a stations array)");
  const StationCalibration* er = est.Station(reference);
  const StationCalibration* tr = truth.Station(reference);
  if (!er || !tr) return InvalidArgument("reference station " + std::to_string(reference) + " is missing from the " + (er ? "truth" : "estimate"));
  const RigidTransform truth_from_est = tr->rig_from_station * er->rig_from_station.Inverse();
  const Eigen::Matrix3d r = truth_from_est.R();
  json rows = json::array();
  double worst_deg = 0, worst_mm = 0;
  for (const json& st : f["stations"]) {
    if (!st.contains("station") || !st["station"].is_number_integer()) return InvalidArgument(fusion_json + ": a station without its number");
    const int id = st["station"].get<int>();
    const std::string where = fusion_json + ", station " + std::to_string(id);
    const StationCalibration* e = est.Station(id);
    const StationCalibration* t = truth.Station(id);
    if (!e || !t || id == reference) continue;
    HAIR_ASSIGN_OR_RETURN(fusion::StationObservability ob, ReadObservability(st, where));
    // Into the truth's frame: the centroid moves, the twist's turn and shift rotate.
    ob.centroid_rig = truth_from_est * ob.centroid_rig;
    Eigen::Vector3d w(ob.weakest_twist[0], ob.weakest_twist[1], ob.weakest_twist[2]), v(ob.weakest_twist[3], ob.weakest_twist[4], ob.weakest_twist[5]);
    w = r * w, v = r * v;
    for (int k = 0; k < 3; ++k) ob.weakest_twist[k] = w[k], ob.weakest_twist[k + 3] = v[k];
    const RigidTransform refined = truth_from_est * e->rig_from_station;
    const PoseError whole = ComparePoses(refined, t->rig_from_station);
    const PoseError kept = ComparePoses(fusion::DeterminedPart(ob, t->rig_from_station, refined), t->rig_from_station);
    worst_deg = std::max(worst_deg, kept.rotation_deg), worst_mm = std::max(worst_mm, kept.translation_m * 1e3);
    rows.push_back({{"station", id},
                    {"determined", ob.determined},
                    {"observability", ob.computed},
                    {"rotation_error_deg", whole.rotation_deg},
                    {"translation_error_mm", whole.translation_m * 1e3},
                    {"determined_rotation_error_deg", kept.rotation_deg},
                    {"determined_translation_error_mm", kept.translation_m * 1e3}});
  }
  char brief[160];
  std::snprintf(brief, sizeof brief, "along the directions the data determines: at most %.3f deg, %.2f mm", worst_deg, worst_mm);
  return std::make_pair(json{{"stations", rows}, {"max_rotation_error_deg", worst_deg}, {"max_translation_error_mm", worst_mm}}, std::string(brief));
}

}  // namespace

int Calibration(const std::string& est_path, const std::string& truth_path, int reference, const std::string& fusion_json) {
  auto est = ReadRigCalibration(est_path);
  if (!est.ok()) return Fail(est.status());
  auto truth = ReadRigCalibration(truth_path);
  if (!truth.ok()) return Fail(truth.status());
  eval::CalibrationErrorOptions o;
  o.reference_station = reference;
  auto r = eval::CompareCalibration(o, *est, *truth);
  if (!r.ok()) return Fail(r.status());
  json st = json::array();
  for (const auto& s : r->stations)
    st.push_back({{"station", s.station_id},
                  {"rotation_error_deg", s.rotation_deg},
                  {"translation_error_mm", s.translation_mm},
                  {"rgb_from_depth_rotation_error_deg", s.rgb_from_depth_rotation_deg},
                  {"rgb_from_depth_translation_error_mm", s.rgb_from_depth_translation_mm},
                  {"dslr_from_rgb_rotation_error_deg", s.dslr_from_rgb_rotation_deg},
                  {"dslr_from_rgb_translation_error_mm", s.dslr_from_rgb_translation_mm},
                  {"depth_focal_error_px", s.depth_focal_error_px},
                  {"rgb_focal_error_px", s.rgb_focal_error_px},
                  {"dslr_focal_error_px", s.dslr_focal_error_px},
                  {"depth_principal_point_error_px", s.depth_principal_error_px},
                  {"rgb_principal_point_error_px", s.rgb_principal_error_px},
                  {"dslr_principal_point_error_px", s.dslr_principal_error_px},
                  {"ir_offset_error_px", s.ir_offset_error_px}});
  json j{{"ok", true},
         {"metric", "calibration"},
         {"estimate", est_path},
         {"truth", truth_path},
         {"reference_station", reference},
         {"stations", st},
         {"max_rotation_error_deg", r->max_rotation_deg},
         {"max_translation_error_mm", r->max_translation_mm},
         {"missing_stations", r->missing_stations},
         {"residuals", r->residuals},
         {"loop_closure_rotation_deg", r->loop_closure_rotation_deg},
         {"loop_closure_translation_mm", r->loop_closure_translation_mm}};
  std::string brief = r->BriefReport();
  if (!fusion_json.empty()) {
    auto d = DeterminedErrors(fusion_json, *est, *truth, reference);
    if (!d.ok()) return Fail(d.status());
    j["determined_part"] = d->first;
    brief += "; " + d->second;
  }
  Print(j, brief);
  return 0;
}

// Moves every station but the reference by exactly rotation_deg (about a random axis, about the
// station's own origin) and translation_mm (in a random direction): a calibration gone stale by
// a known amount, for testing how far a refinement brings it back.
int PerturbRig(const std::string& in, const std::string& out, int reference, double rotation_deg, double translation_mm, uint64_t seed) {
  auto rig = ReadRigCalibration(in);
  if (!rig.ok()) return Fail(rig.status());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  auto random_unit = [&] {
    Eigen::Vector3d v(g(rng), g(rng), g(rng));
    return Eigen::Vector3d(v.normalized());
  };
  json rows = json::array();
  for (auto& st : rig->stations) {
    if (st.station_id == reference) continue;
    const Eigen::Vector3d axis = random_unit(), dir = random_unit();
    const Eigen::Quaterniond dq(Eigen::AngleAxisd(DegToRad(rotation_deg), axis));
    // rig_from_station' = rig_from_station * station_from_moved: the station turns about its own origin.
    const RigidTransform moved(dq, Eigen::Vector3d::Zero());
    st.rig_from_station = st.rig_from_station * moved;
    st.rig_from_station.translation += dir * translation_mm * 1e-3;
    rows.push_back({{"station", st.station_id}, {"axis", {axis.x(), axis.y(), axis.z()}}, {"direction", {dir.x(), dir.y(), dir.z()}}});
  }
  rig->source +=
      ", perturbed by " + std::to_string(rotation_deg) + " deg and " + std::to_string(translation_mm) + " mm (seed " + std::to_string(seed) + ")";
  auto w = WriteRigCalibration(out, *rig);
  if (!w.ok()) return Fail(w);
  Print(json{{"ok", true}, {"out", out}, {"rotation_deg", rotation_deg}, {"translation_mm", translation_mm}, {"seed", seed}, {"stations", rows}},
        "wrote " + out);
  return 0;
}

}  // namespace hair::tools::eval_cli
