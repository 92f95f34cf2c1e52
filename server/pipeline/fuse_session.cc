#include "server/pipeline/fuse_session.h"

#include <nlohmann/json.hpp>

#include "common/codec/jpeg_region.h"
#include "common/core/parallel.h"
#include "common/io/file_util.h"
#include "common/io/ply.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"

namespace hair::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

Result<FusionInputs> LoadFusionInputs(const fs::path& dir, int threads) {
  HAIR_ASSIGN_OR_RETURN(SessionManifest m, ReadManifest(dir));
  if (m.IsCalibration()) return InvalidArgument(dir.string() + ": a calibration session; fusion needs a hair session");
  FusionInputs out;
  out.session_name = fs::weakly_canonical(dir).filename().string();
  std::vector<int> ids;
  for (const auto& s : m.stations) {
    if (s.present) {
      ids.push_back(s.station_id);
    } else {
      out.skipped.push_back("station " + std::to_string(s.station_id) + ": " + (s.missing_reason.empty() ? "missing" : s.missing_reason));
    }
  }
  if (ids.empty()) return FailedPrecondition(dir.string() + ": no station is present in this session");
  std::vector<Result<StationFrames>> frames(ids.size(), Result<StationFrames>(Internal("not loaded")));
  ParallelFor(ids.size(), threads, [&](size_t i) { frames[i] = LoadStationFrames(dir, m, ids[i]); });
  for (size_t i = 0; i < ids.size(); ++i) {
    if (!frames[i].ok()) return frames[i].status();
    StationFrames& f = *frames[i];
    fusion::StationInput in;
    in.station_id = f.station_id;
    in.depth = std::move(f.depth);
    in.kinect_rgb = std::move(f.kinect_rgb);
    if (!f.dslr_jpeg.empty()) {
      auto jpeg = std::make_shared<const std::vector<uint8_t>>(std::move(f.dslr_jpeg));
      const std::string where = (dir / StationFolder(f.station_id) / "dslr.jpg").string();
      in.dslr = [jpeg, where](int x0, int y0, int w, int h) -> Result<JpegRegion> {
        auto r = DecodeJpegRgbRegion(*jpeg, x0, y0, w, h);
        if (!r.ok()) return r.status().WithContext(where);
        return r;
      };
    }
    out.stations.push_back(std::move(in));
  }
  return out;
}

Result<std::string> ReadFaceCascade(const fs::path& path) {
  auto text = ReadFileText(path);
  if (!text.ok()) return text.status().WithContext("face cascade (Debian opencv-data installs " + std::string(kDefaultFaceCascade) + ")");
  return text;
}

namespace {

json PoseJson(const RigidTransform& t) {
  const Eigen::Matrix4d m = t.Matrix();
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

json OverlapJson(const fusion::OverlapScore& s) { return {{"fitness", s.fitness}, {"rmse_mm", s.rmse_m * 1e3}, {"inliers", s.inliers}}; }

}  // namespace

std::string FusionSummaryJson(const fusion::FusionResult& r, const FusionInputs& inputs) {
  const auto& s = r.summary;
  json j;
  j["session"] = inputs.session_name;
  j["skipped_stations"] = inputs.skipped;
  j["background"] = s.background;
  j["face"] = {{"found", s.face.found},
               {"message", s.face.message},
               {"rect_px", {s.face.x, s.face.y, s.face.width, s.face.height}},
               {"face_points", s.face.face_points},
               {"mean_depth_m", s.face.mean_depth_m},
               {"near_z_m", s.face.near_z_m},
               {"far_z_m", s.face.far_z_m},
               {"width_m", s.face.width_m},
               {"relief_m", s.face.relief_m},
               {"detections", s.face.detections}};
  if (s.volume_used)
    j["capture_volume"] = {{"centre_rig_m", {s.volume.centre_rig.x(), s.volume.centre_rig.y(), s.volume.centre_rig.z()}},
                           {"up_rig", {s.volume.up_rig.x(), s.volume.up_rig.y(), s.volume.up_rig.z()}},
                           {"radius_m", s.volume.radius_m},
                           {"below_m", s.volume.below_m},
                           {"above_m", s.volume.above_m}};
  json stations = json::array();
  for (size_t i = 0; i < s.stations.size(); ++i) {
    const auto& st = s.stations[i];
    json steps = json::array();
    for (const auto& f : st.steps) steps.push_back({{"step", f.name}, {"kept", f.kept}, {"removed", f.removed}});
    json js{{"station", st.station_id}, {"steps", steps}, {"points", r.stations[i].cloud.size()}};
    const auto& ob = st.observability;
    if (ob.computed)
      js["observability"] = {{"determined", ob.determined},
                             {"min_eigen_ratio", ob.min_eigen_ratio},
                             {"eigen_ratios", std::vector<double>(ob.eigen_ratios, ob.eigen_ratios + 6)},
                             {"weakest_twist", std::vector<double>(ob.weakest_twist, ob.weakest_twist + 6)},
                             {"weakest_direction", ob.Describe()},
                             {"rotation_share", ob.rotation_share},
                             {"axis_rig", {ob.axis_rig.x(), ob.axis_rig.y(), ob.axis_rig.z()}},
                             {"axis_from_up_deg", ob.axis_from_up_deg},
                             {"axis_offset_mm", ob.axis_offset_m * 1e3},
                             {"centroid_rig_m", {ob.centroid_rig.x(), ob.centroid_rig.y(), ob.centroid_rig.z()}},
                             {"size_m", ob.size_m}};
    else
      js["observability"] = nullptr;
    if (st.drift.computed)
      js["drift"] = {{"refined_vs_given_deg", st.drift.refined_vs_given.rotation_deg},
                     {"refined_vs_given_mm", st.drift.refined_vs_given.translation_m * 1e3},
                     {"warning", st.drift.warning}};
    else
      js["drift"] = nullptr;
    if (st.dslr_used)
      js["dslr"] = {{"seen", st.dslr.seen},
                    {"hidden", st.dslr.hidden},
                    {"outside", st.dslr.outside},
                    {"region_px", {st.dslr.region_x0, st.dslr.region_y0, st.dslr.region_width, st.dslr.region_height}}};
    else
      js["dslr"] = nullptr;
    stations.push_back(js);
  }
  j["stations"] = stations;
  json pairs = json::array();
  for (const auto& p : s.pairs)
    pairs.push_back({{"target", p.target_station},
                     {"source", p.source_station},
                     {"icp", p.icp.BriefReport()},
                     {"termination", hair::TerminationName(p.icp.termination)},
                     {"iterations", p.icp.iterations},
                     {"icp_rmse_mm", p.icp.rmse_m * 1e3},
                     {"used", p.used},
                     {"calibrated_target_from_source", PoseJson(p.calibrated_target_from_source)},
                     {"icp_target_from_source", PoseJson(p.icp_target_from_source)},
                     {"icp_correction_deg", p.correction.rotation_deg},
                     {"icp_correction_mm", p.correction.translation_m * 1e3},
                     {"before", OverlapJson(p.before)},
                     {"after", OverlapJson(p.after)}});
  j["pairs"] = pairs;
  j["refine_method"] = s.refine_method;
  j["joint_icp"] = {{"converged", s.joint.converged()},
                    {"termination", hair::TerminationName(s.joint.termination)},
                    {"iterations", s.joint.iterations},
                    {"initial_cost", s.joint.initial_cost},
                    {"final_cost", s.joint.final_cost},
                    {"message", s.joint.message}};
  j["pose_graph"] = {{"converged", s.graph.converged()},
                     {"iterations", s.graph.iterations},
                     {"initial_cost", s.graph.initial_cost},
                     {"final_cost", s.graph.final_cost},
                     {"message", s.graph.message}};
  json steps = json::array();
  for (const auto& e : s.pass_steps) steps.push_back({{"max_turn_deg", e.rotation_deg}, {"max_move_mm", e.translation_m * 1e3}});
  j["refine_passes"] = s.refine_passes;
  j["pass_steps"] = steps;
  j["refined"] = s.refined;
  j["max_correction_deg"] = s.max_correction_deg, j["max_correction_mm"] = s.max_correction_m * 1e3;
  j["decision"] = s.decision;
  j["drift_warnings"] = s.drift_warnings;
  j["recalibrate"] = !s.drift_warnings.empty();
  j["fitness_before"] = s.fitness_before, j["fitness_after"] = s.fitness_after;
  j["rmse_before_mm"] = s.rmse_before_m * 1e3, j["rmse_after_mm"] = s.rmse_after_m * 1e3;
  json poses = json::object();
  for (const auto& st : r.rig.stations) poses[std::to_string(st.station_id)] = PoseJson(st.rig_from_station);
  j["rig_from_station"] = poses;
  j["merged_points"] = s.merged_points, j["fused_points"] = s.fused_points;
  j["times_s"] = s.times_s;
  j["total_s"] = s.time_s;
  return j.dump(2);
}

Status WriteFusionOutputs(const fs::path& out, const fusion::FusionResult& r, const FusionInputs& inputs) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return IoError(out.string() + ": cannot create the output folder: " + ec.message());
  HAIR_RETURN_IF_ERROR(WritePly(out / "fused.ply", r.fused));
  for (const auto& st : r.stations) {
    const StationCalibration* cal = r.rig.Station(st.station_id);
    HAIR_CHECK(cal != nullptr);
    HAIR_RETURN_IF_ERROR(WritePly(out / ("station-" + std::to_string(st.station_id) + ".ply"), fusion::StationCloudInRig(st, cal->rig_from_station)));
  }
  HAIR_RETURN_IF_ERROR(WriteRigCalibration(out / "rig-fused.yaml", r.rig));
  return WriteFileAtomic(out / "fusion.json", FusionSummaryJson(r, inputs) + "\n");
}

}  // namespace hair::pipeline
