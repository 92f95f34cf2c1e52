#include "server/pipeline/reconstruct_stages.h"

#include <algorithm>
#include <set>
#include <system_error>

#include "common/codec/image_codec.h"
#include "common/codec/jpeg_region.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/strand_annotations.h"
#include "server/pipeline/accuracy_session.h"
#include "server/pipeline/export_session.h"
#include "server/pipeline/fuse_session.h"
#include "server/pipeline/report_session.h"
#include "server/pipeline/stage_cache.h"
#include "server/pipeline/strand_session.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Termination ParseTermination(const std::string& name) {
  for (Termination t : {Termination::kConverged, Termination::kNoConvergence, Termination::kFailed})
    if (name == TerminationName(t)) return t;
  return Termination::kNotRun;
}

namespace {

std::string Size(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// An image of the session against the intrinsics the rig gives its camera.
Status CheckImageSize(const fs::path& session, int station, const std::string& file, const std::string& camera, int width, int height,
                      const Intrinsics& expected) {
  if (width == expected.width && height == expected.height) return Status::Ok();
  return FailedPrecondition("station " + std::to_string(station) + ": " + file + " is " + Size(width, height) + " but the rig's " + camera +
                            " intrinsics are " + Size(expected.width, expected.height) + "; expected a calibration of the rig that captured " +
                            session.string());
}

// The sizes of a station's depth, Kinect RGB and DSLR images against the rig.
Status CheckStationImages(const fs::path& session, const SessionManifest& m, const StationCalibration& cal) {
  const int id = cal.station_id;
  const fs::path folder = session / StationFolder(id);
  {
    HAIR_ASSIGN_OR_RETURN(Bytes png, ReadFileBytes(folder / "depth.png"));
    HAIR_ASSIGN_OR_RETURN(DepthImage depth, DecodeDepthPng(png, m.depth_unit_m));
    HAIR_RETURN_IF_ERROR(CheckImageSize(session, id, "depth.png", "depth", depth.width, depth.height, cal.depth));
  }
  {
    HAIR_ASSIGN_OR_RETURN(Bytes png, ReadFileBytes(folder / "kinect_rgb.png"));
    HAIR_ASSIGN_OR_RETURN(ColorImage rgb, DecodeColor(png));
    HAIR_RETURN_IF_ERROR(CheckImageSize(session, id, "kinect_rgb.png", "RGB", rgb.width, rgb.height, cal.rgb));
  }
  std::error_code ec;
  if (!fs::exists(folder / "dslr.jpg", ec))
    return FailedPrecondition("station " + std::to_string(id) + ": " + (folder / "dslr.jpg").string() +
                              " is missing; expected the DSLR photo the strand stage reads");
  HAIR_ASSIGN_OR_RETURN(Bytes jpeg, ReadFileBytes(folder / "dslr.jpg"));
  auto corner = DecodeJpegGrayRegion(jpeg, 0, 0, 8, 8);
  if (!corner.ok()) return corner.status().WithContext("station " + std::to_string(id) + ": dslr.jpg");
  return CheckImageSize(session, id, "dslr.jpg", "DSLR", corner->full_width, corner->full_height, cal.dslr);
}

std::string StationList(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s.empty() ? "none" : s;
}

}  // namespace

Result<ReconstructInputs> ValidateReconstructInputs(const ReconstructOptions& o) {
  ReconstructInputs in;
  std::error_code ec;
  // The output folder: new, empty, or one hair-reconstruct wrote.
  if (fs::exists(o.out_dir, ec)) {
    if (!fs::is_directory(o.out_dir, ec)) return FailedPrecondition(o.out_dir.string() + " is a file; expected a folder for the reconstruction");
    if (!fs::is_empty(o.out_dir, ec) && !fs::exists(o.out_dir / ".cache", ec) && !fs::exists(o.out_dir / "summary.json", ec))
      return FailedPrecondition(o.out_dir.string() + " holds files hair-reconstruct did not write; expected a new or empty folder, or an earlier " +
                                "reconstruction to update");
  }
  // The session: a hair session whose files are the manifest's.
  if (!fs::is_directory(o.session, ec))
    return NotFound("session " + o.session.string() + " is not a folder; expected a session folder with a manifest.json");
  HAIR_ASSIGN_OR_RETURN(in.manifest, ReadManifest(o.session));
  if (in.manifest.IsCalibration())
    return InvalidArgument(o.session.string() + " is a calibration session (manifest kind " + in.manifest.kind +
                           "); expected a hair session (kind CAPTURE_KIND_HAIR): give calibration sessions to hair-calibrate");
  HAIR_ASSIGN_OR_RETURN(VerifyReport verify, VerifySession(o.session));
  if (!verify.ok()) {
    std::string what;
    for (size_t i = 0; i < verify.problems.size() && i < 4; ++i) what += (i ? "; " : "") + verify.problems[i].path + ": " + verify.problems[i].what;
    if (verify.problems.size() > 4) what += "; and " + std::to_string(verify.problems.size() - 4) + " more";
    return DataLoss(o.session.string() + ": " + what + "; expected every file as the manifest lists it (size and sha256): the session is damaged");
  }
  HAIR_ASSIGN_OR_RETURN(in.manifest_sha256, Sha256File(o.session / "manifest.json"));

  // The calibration, and that it is this rig's.
  if (!fs::is_regular_file(o.calibration, ec))
    return NotFound("calibration " + o.calibration.string() + " does not exist; expected hair-calibrate's rig YAML");
  auto rig = ReadRigCalibration(o.calibration);
  if (!rig.ok()) return rig.status().WithContext("calibration " + o.calibration.string() + " (expected hair-calibrate's rig YAML)");
  in.rig = std::move(*rig);
  if (in.rig.stations.empty())
    return FailedPrecondition("calibration " + o.calibration.string() + " has no station; expected one per station of the rig");
  HAIR_ASSIGN_OR_RETURN(in.calibration_sha256, Sha256File(o.calibration));
  std::vector<int> rig_ids, session_ids;
  for (const StationCalibration& s : in.rig.stations) rig_ids.push_back(s.station_id);
  for (const ManifestStation& s : in.manifest.stations) session_ids.push_back(s.station_id);
  for (const ManifestStation& s : in.manifest.stations) {
    if (!s.present) {
      const std::string why = "station " + std::to_string(s.station_id) +
                              " is missing from the session (manifest: " + (s.missing_reason.empty() ? "not present" : s.missing_reason) + ")";
      if (!o.allow_missing_stations) return FailedPrecondition(why + "; expected every station of the rig, or --allow-missing-stations");
      in.left_out.push_back(why);
      continue;
    }
    const StationCalibration* cal = in.rig.Station(s.station_id);
    if (!cal)
      return FailedPrecondition("station " + std::to_string(s.station_id) + " is in the session but not in the calibration " +
                                o.calibration.string() + " (its stations: " + StationList(rig_ids) +
                                "); expected a calibration of the rig that captured the session");
    HAIR_RETURN_IF_ERROR(CheckStationImages(o.session, in.manifest, *cal));
    in.stations.push_back(s.station_id);
  }
  for (int id : rig_ids)
    if (std::find(session_ids.begin(), session_ids.end(), id) == session_ids.end()) {
      const std::string why =
          "station " + std::to_string(id) + " of the calibration is missing from the session (its stations: " + StationList(session_ids) + ")";
      if (!o.allow_missing_stations) return FailedPrecondition(why + "; expected every station of the rig, or --allow-missing-stations");
      in.left_out.push_back(why);
    }
  if (in.stations.size() < 2)
    return FailedPrecondition("the session has " + std::to_string(in.stations.size()) + " usable station(s) (" + StationList(in.stations) +
                              "); expected at least 2 for fusion");

  // The annotation file, the face cascade and the truth.
  if (!o.annotations.empty()) {
    auto ann = ReadStrandAnnotations(o.annotations);
    if (!ann.ok()) return ann.status().WithContext("annotations " + o.annotations.string() + " (expected a strand annotation file, v1)");
    HAIR_ASSIGN_OR_RETURN(in.annotations_sha256, Sha256File(o.annotations));
  }
  if (o.fusion.background == fusion::BackgroundMethod::kAuto || o.fusion.background == fusion::BackgroundMethod::kFace) {
    HAIR_ASSIGN_OR_RETURN(in.face_cascade_xml, ReadFaceCascade(o.face_cascade));
    const std::string& x = in.face_cascade_xml;
    in.face_cascade_sha256 = Sha256Hex(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(x.data()), x.size()));
  }
  if (o.render) {
    HAIR_RETURN_IF_ERROR(CheckBlender(o.blender_executable).WithContext("the render stage (run without it: --no-render)"));
    HAIR_ASSIGN_OR_RETURN(const fs::path script, FindBlenderScript());
    HAIR_ASSIGN_OR_RETURN(in.blender_script_sha256, Sha256File(script));
  }
  if (!o.truth_dir.empty()) {
    if (!fs::exists(o.truth_dir / "strands.hair", ec))
      return NotFound("truth " + o.truth_dir.string() + " has no strands.hair; expected the simulator's truth/<session> folder");
    HAIR_ASSIGN_OR_RETURN(in.truth_files, HashFolder(o.truth_dir));
    if (const fs::path rig = o.truth_dir.parent_path() / "rig.yaml"; fs::exists(rig, ec)) {
      HAIR_ASSIGN_OR_RETURN(in.truth_rig_sha256, Sha256File(rig));
    }
  }
  return in;
}

namespace {

// A stage's outcome from its summary: how it ended, its brief report (each summary type's own, so a
// template: BriefReport is not virtual), and its summary JSON.
template <class Summary>
StageOutcome OutcomeOf(const Summary& summary, const std::string& summary_json) {
  StageOutcome out;
  out.summary = json::parse(summary_json);
  out.termination = summary.termination;
  out.message = summary.BriefReport();
  return out;
}

json FusionKeyJson(const fusion::FusionOptions& f) {
  const fusion::IcpOptions& i = f.icp;
  return {{"background", fusion::BackgroundMethodName(f.background)},
          {"front_station", f.front_station},
          {"normal_radius_px", f.normal_radius_px},
          {"dslr_texture", f.dslr_texture},
          {"refine", f.refine},
          {"refine_passes", f.refine_passes},
          {"joint_icp", f.joint_icp},
          {"joint_min_eigen_ratio", f.joint_min_eigen_ratio},
          {"icp",
           {{"max_correspondence_m", i.max_correspondence_m},
            {"initial_correspondence_m", i.initial_correspondence_m},
            {"correspondence_decay", i.correspondence_decay},
            {"source_voxel_m", i.source_voxel_m},
            {"max_normal_angle_deg", i.max_normal_angle_deg},
            {"min_eigen_ratio", i.min_eigen_ratio},
            {"max_iterations", i.max_iterations},
            {"min_correspondences", i.min_correspondences},
            {"min_robust_scale_m", i.min_robust_scale_m},
            {"symmetric", i.symmetric}}},
          {"icp_max_roughness_m", f.icp_max_roughness_m},
          {"graph", {{"prior_rotation_deg", f.graph.prior_rotation_deg}, {"prior_translation_m", f.graph.prior_translation_m}}},
          {"volume_radius_m", f.volume.radius_m},
          {"max_correction_deg", f.max_correction_deg},
          {"max_correction_m", f.max_correction_m},
          {"drift_warning_deg", f.drift_warning_deg},
          {"drift_warning_m", f.drift_warning_m},
          {"determined_min_eigen_ratio", f.determined_min_eigen_ratio},
          {"fitness_voxel_m", f.fitness_voxel_m},
          {"fitness_distance_m", f.fitness_distance_m},
          {"voxel_m", f.voxel_m}};
}

json StrandKeyJson(const StrandSessionOptions& s) {
  return {{"segmentation", SegmentationMethodName(s.segmentation)},
          {"head_region_dilate_px", s.head_region_dilate_px},
          {"bare_surface_reach_m", s.bare_surface_reach_m},
          {"table6_keep_one_in", s.table6_keep_one_in},
          {"overlay_width_px", s.overlay_width_px},
          {"segment",
           {{"prior_weight", s.segment.prior_weight},
            {"guided_radius_fraction", s.segment.guided_radius_fraction},
            {"guided_eps", s.segment.guided_eps},
            {"guided_threshold", s.segment.guided_threshold}}},
          {"smoothing",
           {{"samples", s.smoothing.samples},
            {"median_window", s.smoothing.median_window},
            {"average_window", s.smoothing.average_window},
            {"control_points", s.smoothing.control_points}}},
          {"merge",
           {{"sample_step_m", s.merge.sample_step_m},
            {"overlap_distance_m", s.merge.overlap_distance_m},
            {"overlap_angle_deg", s.merge.overlap_angle_deg},
            {"min_overlap_share", s.merge.min_overlap_share}}},
          {"roots",
           {{"path", strands::RootPathName(s.roots.path)},
            {"on_scalp_m", s.roots.on_scalp_m},
            {"direction_arc_m", s.roots.direction_arc_m},
            {"lead", s.roots.lead},
            {"flow_radius_m", s.roots.flow_radius_m},
            {"flow_samples", s.roots.flow_samples},
            {"min_descent_deg", s.roots.min_descent_deg},
            {"flow_follow", s.roots.flow_follow},
            {"max_extension_m", s.roots.max_extension_m},
            {"max_turn_deg", s.roots.max_turn_deg},
            {"max_inside_m", s.roots.max_inside_m},
            {"sample_step_m", s.roots.sample_step_m},
            {"drop_unreachable", s.roots.drop_unreachable}}}};
}

// The fusion stage, as hair-fuse session runs it.
StageSpec FuseStage(const ReconstructOptions& o) {
  StageSpec s;
  s.name = "fuse";
  s.weight = 3;
  s.options = FusionKeyJson(o.fusion);
  s.inputs = [](const ReconstructInputs& in) -> Result<json> {
    return json{{"software", HAIR_VERSION},
                {"manifest_sha256", in.manifest_sha256},
                {"calibration_sha256", in.calibration_sha256},
                {"face_cascade_sha256", in.face_cascade_sha256}};
  };
  s.run = [&o](const ReconstructInputs& in, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    fusion::FusionOptions fo = o.fusion;
    fo.face_cascade_xml = in.face_cascade_xml;
    if (!ReportProgress(progress, 0.02, "loading " + std::to_string(in.stations.size()) + " stations")) return Cancelled("cancelled");
    HAIR_ASSIGN_OR_RETURN(FusionInputs inputs, LoadFusionInputs(o.session, fo.threads));
    // Under allow_missing_stations, a station the rig lacks was left out by the checks.
    std::erase_if(inputs.stations, [&](const fusion::StationInput& st) {
      return std::find(in.stations.begin(), in.stations.end(), st.station_id) == in.stations.end();
    });
    if (!ReportProgress(progress, 0.15, "clouds, ICP and merge of " + std::to_string(inputs.stations.size()) + " stations"))
      return Cancelled("cancelled");
    HAIR_ASSIGN_OR_RETURN(fusion::FusionResult fused, fusion::FuseStations(fo, in.rig, inputs.stations));
    if (!ReportProgress(progress, 0.9, "writing fused.ply and the station clouds")) return Cancelled("cancelled");
    HAIR_RETURN_IF_ERROR(WriteFusionOutputs(staging, fused, inputs));
    StageOutcome out = OutcomeOf(fused.summary, FusionSummaryJson(fused, inputs));
    for (const std::string& d : fused.summary.drift_warnings) out.message += "; " + d;
    return out;
  };
  return s;
}

// The strand stage, as hair-strands run runs it, on the fused rig and clouds.
StageSpec StrandsStage(const ReconstructOptions& o) {
  StageSpec s;
  s.name = "strands";
  s.weight = 4;
  s.options = StrandKeyJson(o.strands);
  s.inputs = [](const ReconstructInputs& in) -> Result<json> {
    return json{{"manifest_sha256", in.manifest_sha256}, {"annotations_sha256", in.annotations_sha256}};
  };
  s.run = [&o](const ReconstructInputs&, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    StrandSessionOptions so = o.strands;
    so.annotations = o.annotations;
    so.progress = progress;
    HAIR_ASSIGN_OR_RETURN(StrandSessionResult r, RunStrandSession(so, o.session, o.out_dir / "rig-fused.yaml", o.out_dir, staging));
    return OutcomeOf(r.summary, StrandSummaryJson(r, so));
  };
  return s;
}

// The strand files and clouds for other tools: strands.obj, strands.hair read back, export.json.
StageSpec ExportStage(const ReconstructOptions&) {
  StageSpec s;
  s.name = "export";
  s.weight = 0.3;
  s.reads_folder = true;
  const ExportFilesOptions eo;
  s.options = {{"stage", eo.stage}, {"readback_tolerance_m", eo.readback_tolerance_m}};
  s.inputs = [](const ReconstructInputs&) -> Result<json> { return json::object(); };
  s.run = [](const ReconstructInputs&, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    HAIR_ASSIGN_OR_RETURN(ExportFilesResult r, RunExportFiles(ExportFilesOptions{}, staging, progress));
    return OutcomeOf(r.summary, ExportFilesSummaryJson(r));
  };
  return s;
}

RenderSessionOptions RenderOptionsOf(const ReconstructOptions& o) {
  RenderSessionOptions r;
  r.quality = o.quality == "full" ? RenderQuality::kFull : RenderQuality::kPreview;
  r.simulate = o.simulate;
  r.blender_executable = o.blender_executable;
  r.render_width_px = o.render_width_px;
  r.samples = o.samples;
  r.threads = std::clamp(o.fusion.threads, 1, 64);
  return r;
}

// The Blender particle-hair scene and its renders, on the fused rig.
StageSpec RenderStage(const ReconstructOptions& o) {
  StageSpec s;
  s.name = "render";
  s.weight = 3;
  s.reads_folder = true;
  const RenderSessionOptions r = RenderOptionsOf(o);
  s.options = {{"quality", RenderQualityName(r.quality)},
               {"simulate", r.simulate},
               {"blender", r.blender_executable},
               {"render_width_px", r.render_width_px},
               {"samples", r.samples},
               {"children_per_guide", r.children_per_guide},
               {"keys_per_guide", r.keys_per_guide},
               {"child_radius", r.child_radius},
               {"strand_diameter_m", r.strand_diameter_m},
               {"sim_frames", r.sim_frames},
               {"sim_turn_deg", r.sim_turn_deg},
               {"sim_width_px", r.sim_width_px}};
  s.inputs = [](const ReconstructInputs& in) -> Result<json> {
    return json{{"manifest_sha256", in.manifest_sha256}, {"blender_script_sha256", in.blender_script_sha256}};
  };
  s.run = [&o](const ReconstructInputs&, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    HAIR_ASSIGN_OR_RETURN(RenderSessionResult r, RunRenderSession(RenderOptionsOf(o), o.session, o.out_dir / "rig-fused.yaml", staging, progress));
    return OutcomeOf(r.summary, RenderSummaryJson(r));
  };
  return s;
}

// The reconstruction against the simulator's truth: accuracy.json.
StageSpec AccuracyStage(const ReconstructOptions& o) {
  StageSpec s;
  s.name = "accuracy";
  s.weight = 1;
  s.reads_folder = true;
  const AccuracyOptions a;
  s.options = {{"strands_stage", a.strands_stage}, {"visible", a.visible}, {"cloud", a.cloud}, {"render_threshold", a.render_threshold}};
  s.inputs = [](const ReconstructInputs& in) -> Result<json> {
    return json{{"truth_files", in.truth_files}, {"truth_rig_sha256", in.truth_rig_sha256}};
  };
  s.run = [&o](const ReconstructInputs&, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    AccuracyOptions a;
    a.truth_dir = o.truth_dir;
    HAIR_ASSIGN_OR_RETURN(AccuracyResult r, RunAccuracySession(a, o.out_dir / "rig-fused.yaml", staging, progress));
    return OutcomeOf(r.summary, AccuracySummaryJson(r));
  };
  return s;
}

// report.html, from every output in the folder and the summary of the stages so far.
StageSpec ReportStage(const ReconstructOptions& o) {
  StageSpec s;
  s.name = "report";
  s.weight = 0.5;
  s.reads_folder = true;
  s.reads_summary = true;
  const ReportOptions r;
  s.options = {{"image_width_px", r.image_width_px},
               {"cloud_points", r.cloud_points},
               {"jpeg_quality", r.jpeg_quality},
               {"overlay_width_px", r.overlay_width_px},
               {"render", o.render}};
  s.inputs = [](const ReconstructInputs& in) -> Result<json> { return json{{"manifest_sha256", in.manifest_sha256}}; };
  s.run = [&o](const ReconstructInputs&, const fs::path& staging, const StageProgress& progress) -> Result<StageOutcome> {
    HAIR_ASSIGN_OR_RETURN(ReportResult r, WriteReportHtml(ReportOptions{}, o.session, o.out_dir / "rig-fused.yaml", staging, progress));
    return OutcomeOf(r.summary, ReportSummaryJson(r));
  };
  return s;
}

}  // namespace

const std::vector<std::string>& AllReconstructStageNames() {
  static const std::vector<std::string> names = {"fuse", "strands", "export", "render", "accuracy", "report"};
  return names;
}

std::vector<StageSpec> ReconstructStages(const ReconstructOptions& o) {
  std::vector<StageSpec> stages;
  stages.push_back(FuseStage(o));
  stages.push_back(StrandsStage(o));
  stages.push_back(ExportStage(o));
  if (o.render) stages.push_back(RenderStage(o));
  if (!o.truth_dir.empty()) stages.push_back(AccuracyStage(o));
  stages.push_back(ReportStage(o));
  return stages;
}

json ControllerOptionsJson(const ReconstructOptions& o) {
  return {{"annotations", o.annotations.string()},
          {"quality", o.quality},
          {"simulate", o.simulate},
          {"render", o.render},
          {"blender", o.blender_executable},
          {"render_width_px", o.render_width_px},
          {"samples", o.samples},
          {"truth", o.truth_dir.string()},
          {"force", o.force},
          {"allow_missing_stations", o.allow_missing_stations},
          {"face_cascade", o.face_cascade.string()},
          {"fusion", FusionKeyJson(o.fusion)},
          {"strands", StrandKeyJson(o.strands)}};
}

}  // namespace hair::pipeline
