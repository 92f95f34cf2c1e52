#include "server/pipeline/export_session.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>

#include "common/codec/image_codec.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/io/strands_json.h"
#include "server/eval/mask_metrics.h"
#include "server/export/blender_scene.h"
#include "server/export/render_images.h"
#include "server/export/strand_obj.h"
#include "server/hair/smoothing.h"
#include "server/pipeline/strand_session.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Result<RenderQuality> ParseRenderQuality(const std::string& name) {
  if (name == "preview") return RenderQuality::kPreview;
  if (name == "full") return RenderQuality::kFull;
  return InvalidArgument("render quality '" + name + "': expected 'preview' or 'full'");
}

const char* RenderQualityName(RenderQuality q) { return q == RenderQuality::kFull ? "full" : "preview"; }

namespace {

size_t CountPoints(const std::vector<Strand>& strands) {
  size_t n = 0;
  for (const Strand& s : strands) n += s.points.size();
  return n;
}

// The largest point distance between two strand sets, or an error saying how they differ.
Result<double> CompareStrands(const std::vector<Strand>& a, const std::vector<Strand>& b, const std::string& what_a, const std::string& what_b) {
  if (a.size() != b.size())
    return DataLoss(what_b + " holds " + std::to_string(b.size()) + " strands but " + what_a + " " + std::to_string(a.size()));
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].points.size() != b[i].points.size())
      return DataLoss(what_b + "'s strand " + std::to_string(i) + " has " + std::to_string(b[i].points.size()) + " points but " + what_a + "'s " +
                      std::to_string(a[i].points.size()));
    for (size_t k = 0; k < a[i].points.size(); ++k) {
      const auto& p = a[i].points[k];
      const auto& q = b[i].points[k];
      worst =
          std::max(worst, std::sqrt(double(p[0] - q[0]) * (p[0] - q[0]) + double(p[1] - q[1]) * (p[1] - q[1]) + double(p[2] - q[2]) * (p[2] - q[2])));
    }
  }
  return worst;
}

Status CheckCancel(const StageProgress& progress, double fraction, const std::string& step) {
  if (!ReportProgress(progress, fraction, step)) return Cancelled("stopped on request at: " + step);
  return Status::Ok();
}

}  // namespace

Status ExportFilesOptions::Validate() const {
  if (stage.empty()) return InvalidArgument("stage: the strands.json stage to export must not be empty (e.g. 'final')");
  if (!(readback_tolerance_m > 0)) return InvalidArgument("readback_tolerance_m must be > 0, got " + std::to_string(readback_tolerance_m));
  return Status::Ok();
}

std::string ExportFilesSummary::BriefReport() const {
  return StageSummary::BriefReport() + ": " + std::to_string(strands) + " strands of " + std::to_string(points) + " points, strands.hair " +
         (hair_readback_ok ? "checked" : "NOT checked") + ", " + std::to_string(files.size()) + " files";
}

Result<ExportFilesResult> RunExportFiles(const ExportFilesOptions& o, const fs::path& dir, const StageProgress& progress) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  Stopwatch sw;
  ExportFilesResult result;
  ExportFilesSummary& s = result.summary;
  std::vector<fs::path> written;
  auto fail = [&](Status st) {
    std::error_code ec;
    for (const fs::path& p : written) fs::remove(p, ec);
    return st;
  };
  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.0, "reading strands.json"));
  HAIR_ASSIGN_OR_RETURN(const StrandSet set, ReadStrandsJson(dir / "strands.json"));
  const std::vector<StrandRecord>* records = set.Stage(o.stage);
  if (!records) return FailedPrecondition((dir / "strands.json").string() + " has no '" + o.stage + "' stage; run the strand stage first");
  std::vector<Strand> strands;
  for (const StrandRecord& r : *records) strands.push_back(r.strand);
  s.strands = strands.size();
  s.points = CountPoints(strands);

  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.2, "checking strands.hair"));
  HAIR_ASSIGN_OR_RETURN(const HairFile hair, ReadHairFile(dir / "strands.hair"));
  HAIR_ASSIGN_OR_RETURN(s.hair_readback_max_error_m,
                        CompareStrands(strands, hair.ToStrands(), "strands.json's '" + o.stage + "' stage", (dir / "strands.hair").string()));
  if (s.hair_readback_max_error_m > o.readback_tolerance_m)
    return DataLoss((dir / "strands.hair").string() + " differs from strands.json's '" + o.stage + "' stage by up to " +
                    std::to_string(s.hair_readback_max_error_m) + " m (tolerance " + std::to_string(o.readback_tolerance_m) + " m)");
  s.hair_readback_ok = true;

  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.4, "writing strands.obj"));
  const fs::path obj = dir / "strands.obj";
  HAIR_RETURN_IF_ERROR(WriteStrandObj(obj, strands, "hair-rig strands.obj: strands.json's '" + o.stage + "' stage\nrig frame of the calibration"));
  written.push_back(obj);
  s.files.push_back("strands.obj");
  {
    Result<std::vector<Strand>> back = ReadStrandObj(obj);
    if (!back.ok()) return fail(back.status().WithContext("reading strands.obj back"));
    std::vector<Strand> kept;
    for (const Strand& st : strands)
      if (st.points.size() >= 2) kept.push_back(st);
    Result<double> err = CompareStrands(kept, *back, "strands.json", obj.string());
    if (!err.ok()) return fail(err.status());
    if (*err > 1e-5) return fail(DataLoss(obj.string() + " read back differs by " + std::to_string(*err) + " m"));
    s.obj_readback_ok = true;
  }

  if (Status st = CheckCancel(progress, 0.6, "checking the PLY clouds"); !st.ok()) return fail(st);
  for (const char* name : {"fused.ply", "hair_cloud.ply"}) {
    Result<PlyData> ply = ReadPly(dir / name);
    if (!ply.ok()) return fail(ply.status().WithContext(std::string(name) + " does not load"));
    (std::string(name) == "fused.ply" ? s.fused_points : s.hair_cloud_points) = ply->cloud.points.size();
  }
  s.termination = Termination::kConverged;
  s.message = "strands.obj written and read back, strands.hair checked, the PLY clouds load";
  s.files.push_back("export.json");
  s.time_s = sw.ElapsedS();
  if (Status st = WriteFileAtomic(dir / "export.json", ExportFilesSummaryJson(result) + "\n"); !st.ok()) return fail(st);
  ReportProgress(progress, 1.0, "done");
  return result;
}

std::string ExportFilesSummaryJson(const ExportFilesResult& r) {
  const ExportFilesSummary& s = r.summary;
  return json{{"stage", "export"},
              {"termination", TerminationName(s.termination)},
              {"message", s.message},
              {"time_s", s.time_s},
              {"strands", s.strands},
              {"points", s.points},
              {"files", s.files},
              {"strands_hair_readback", {{"ok", s.hair_readback_ok}, {"max_error_m", s.hair_readback_max_error_m}}},
              {"strands_obj_readback", s.obj_readback_ok},
              {"fused_points", s.fused_points},
              {"hair_cloud_points", s.hair_cloud_points},
              {"summary", s.BriefReport()}}
      .dump(2);
}

// ---------------------------------------------------------------------------------------------
// Render.

Status RenderSessionOptions::Validate() const {
  if (blender_executable.empty()) return InvalidArgument("blender_executable must not be empty (e.g. 'blender')");
  if (render_width_px != 0 && (render_width_px < 16 || render_width_px > 8192))
    return InvalidArgument("render_width_px must be 0 (by quality) or 16..8192, got " + std::to_string(render_width_px));
  if (samples != 0 && (samples < 1 || samples > 4096))
    return InvalidArgument("samples must be 0 (by quality) or 1..4096, got " + std::to_string(samples));
  if (children_per_guide < -1 || children_per_guide > 1000)
    return InvalidArgument("children_per_guide must be -1 (by quality) or 0..1000, got " + std::to_string(children_per_guide));
  if (keys_per_guide < 2 || keys_per_guide > 100) return InvalidArgument("keys_per_guide must be 2..100, got " + std::to_string(keys_per_guide));
  if (strand_diameter_m < 0 || strand_diameter_m > 0.01)
    return InvalidArgument("strand_diameter_m must be 0 (by quality) or in (0, 0.01], got " + std::to_string(strand_diameter_m));
  if (!(child_radius > 0)) return InvalidArgument("child_radius must be > 0, got " + std::to_string(child_radius));
  if (sim_frames < 2 || sim_frames > 500) return InvalidArgument("sim_frames must be 2..500, got " + std::to_string(sim_frames));
  if (sim_width_px < 16 || sim_width_px > 2048) return InvalidArgument("sim_width_px must be 16..2048, got " + std::to_string(sim_width_px));
  if (threads < 1 || threads > 64) return InvalidArgument("threads must be 1..64, got " + std::to_string(threads));
  if (!head_mesh.empty() && !fs::exists(head_mesh)) return NotFound("head mesh " + head_mesh.string() + " does not exist");
  return Status::Ok();
}

std::string RenderSessionSummary::BriefReport() const {
  std::string s = StageSummary::BriefReport() + ": " + std::to_string(guides) + " guides x " + std::to_string(children_per_guide) + " children, " +
                  std::to_string(stations.size()) + " stations rendered at " + std::to_string(width_px) + "x" + std::to_string(height_px);
  if (!stations.empty()) {
    double iou = 0;
    for (const StationRender& r : stations) iou += r.iou;
    char buf[64];
    std::snprintf(buf, sizeof buf, ", mean silhouette IoU %.3f", iou / double(stations.size()));
    s += buf;
  }
  return s;
}

Result<fs::path> FindBlenderScript() {
  if (const char* env = std::getenv("HAIR_BLENDER_SCRIPT"); env && *env) {
    if (fs::exists(env)) return fs::path(env);
    return NotFound(std::string("HAIR_BLENDER_SCRIPT names ") + env + ", which does not exist");
  }
  std::vector<fs::path> tried;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) tried.push_back(exe.parent_path().parent_path() / "share" / "hair-rig" / "blender" / "hair_scene.py");
#ifdef HAIR_BLENDER_SCRIPT_SOURCE
  tried.push_back(fs::path(HAIR_BLENDER_SCRIPT_SOURCE));
#endif
  std::string where;
  for (const fs::path& p : tried) {
    if (fs::exists(p)) return p;
    where += (where.empty() ? "" : ", ") + p.string();
  }
  return NotFound("the Blender script hair_scene.py is not installed (looked in " + where + "); set HAIR_BLENDER_SCRIPT");
}

namespace {

Status CheckBlenderOnce(const std::string& executable) {
  char tmpl[] = "/tmp/hair-blender-version-XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) return IoError("cannot make a temporary file for 'blender --version'");
  close(fd);
  const fs::path log = tmpl;
  std::string first;
  Result<ChildRun> run = RunChildProcess(executable, {"--version"}, log, [&](const std::string& line) {
    if (first.empty() && line.rfind("Blender ", 0) == 0) first = line;
    return true;
  });
  const std::string tail = LastLines(log, 5);
  std::error_code ec;
  fs::remove(log, ec);
  if (!run.ok())
    return FailedPrecondition("Blender is needed for the render stage: " + run.status().message() + "; install it (apt-get install blender)");
  if (run->exit_code != 0) return FailedPrecondition("'" + executable + " --version' failed (exit " + std::to_string(run->exit_code) + "): " + tail);
  std::smatch m;
  if (!std::regex_search(first, m, std::regex("^Blender (\\d+)\\.(\\d+)")))
    return FailedPrecondition("'" + executable + " --version' did not print a Blender version: " + tail);
  if (std::stoi(m[1]) < 3) return FailedPrecondition("the render stage needs Blender 3.x or newer, '" + executable + "' is " + first);
  return Status::Ok();
}

}  // namespace

Status CheckBlender(const std::string& executable) {
  // Blender takes seconds to start; a process checks each executable once.
  static std::mutex mu;
  static std::map<std::string, Status> checked;
  std::lock_guard<std::mutex> lock(mu);
  auto it = checked.find(executable);
  if (it == checked.end()) it = checked.emplace(executable, CheckBlenderOnce(executable)).first;
  return it->second;
}

namespace {

struct Defaults {
  int width_px, samples, children;
  double strand_diameter_m;
};

Defaults ByQuality(const RenderSessionOptions& o) {
  const bool full = o.quality == RenderQuality::kFull;
  Defaults d{full ? 1188 : 594, full ? 128 : 16, full ? 350 : 10, full ? 0.00012 : 0.0015};
  if (o.render_width_px) d.width_px = o.render_width_px;
  if (o.samples) d.samples = o.samples;
  if (o.children_per_guide >= 0) d.children = o.children_per_guide;
  if (o.strand_diameter_m > 0) d.strand_diameter_m = o.strand_diameter_m;
  return d;
}

json MatJson(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

Eigen::Vector3d Vec3(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

// skull.json: the emitter's centre (rig frame) and semi-axes (along the subject frame's axes).
Status ReadSkullEmitter(const fs::path& path, Eigen::Vector3d* centre_rig, Eigen::Vector3d* semi_axes_subject) {
  HAIR_ASSIGN_OR_RETURN(const std::string text, ReadFileText(path));
  try {
    const json j = json::parse(text);
    if (j.contains("ellipsoid")) {
      *centre_rig = Vec3(j["ellipsoid"]["centre_m"]);
      *semi_axes_subject = Vec3(j["ellipsoid"]["semi_axes_m"]);
    } else {
      const json& sp = j.contains("scalp") ? j["scalp"] : j.at("robust");
      *centre_rig = Vec3(sp["centre_m"]);
      const double r = sp.at("radius_m").get<double>();
      *semi_axes_subject = {r, r, r};
    }
  } catch (const std::exception& e) {
    return InvalidArgument(path.string() + ": not the strand stage's skull.json (" + e.what() + ")");
  }
  if (!(semi_axes_subject->minCoeff() > 0)) return InvalidArgument(path.string() + ": the skull's axes must be positive");
  return Status::Ok();
}

struct StationCamera {
  int station_id = 0;
  const StationCalibration* calibration = nullptr;
  Intrinsics render_k;  // the DSLR's intrinsics at the render's size
  BlenderCamera camera;
};

}  // namespace

Result<RenderSessionResult> RunRenderSession(const RenderSessionOptions& o, const fs::path& session, const fs::path& calibration, const fs::path& dir,
                                             const StageProgress& progress) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  Stopwatch sw;
  const Defaults d = ByQuality(o);
  RenderSessionResult result;
  RenderSessionSummary& sum = result.summary;
  sum.quality = RenderQualityName(o.quality);
  sum.samples = d.samples;
  sum.children_per_guide = d.children;
  sum.keys_per_guide = o.keys_per_guide;

  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.0, "checking Blender"));
  fs::path script = o.blender_script;
  if (script.empty()) {
    HAIR_ASSIGN_OR_RETURN(script, FindBlenderScript());
  } else if (!fs::exists(script)) {
    return NotFound("the Blender script " + script.string() + " does not exist");
  }
  HAIR_RETURN_IF_ERROR(CheckBlender(o.blender_executable));

  // Inputs.
  HAIR_ASSIGN_OR_RETURN(const RigCalibration rig, ReadRigCalibration(calibration));
  HAIR_ASSIGN_OR_RETURN(const SessionManifest manifest, ReadManifest(session));
  if (manifest.IsCalibration()) return InvalidArgument(session.string() + ": a calibration session; the render stage needs a hair session");
  HAIR_ASSIGN_OR_RETURN(const StrandSet set, ReadStrandsJson(dir / "strands.json"));
  const std::vector<StrandRecord>* final_records = set.Stage("final");
  if (!final_records) return FailedPrecondition((dir / "strands.json").string() + " has no 'final' stage; run the strand stage first");
  Eigen::Vector3d centre_rig, semi_axes_subject;
  HAIR_RETURN_IF_ERROR(ReadSkullEmitter(dir / "skull.json", &centre_rig, &semi_axes_subject));

  // Frames: rig -> subject (+Y up, SubjectFromRig, as the strand stage) -> Blender (+Z up).
  const RigidTransform subject_from_rig = SubjectFromRig(rig);
  const RigidTransform world_from_rig = BlenderFromSubject() * subject_from_rig;

  BlenderSceneSpec spec;
  for (const StrandRecord& r : *final_records) {
    if (r.strand.points.size() < 2) continue;
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : r.strand.points) pts.push_back(world_from_rig * Eigen::Vector3d(p[0], p[1], p[2]));
    Strand g;
    for (const Eigen::Vector3d& p : strands::ResampleByArcLength(pts, o.keys_per_guide))
      g.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    spec.guides.push_back(std::move(g));
  }
  if (spec.guides.empty()) return FailedPrecondition((dir / "strands.json").string() + ": the 'final' stage has no strand to render");
  sum.guides = spec.guides.size();

  spec.emitter.centre_m = world_from_rig * centre_rig;
  // Subject axes (x, y up, z front) are Blender's (x, z, -y).
  spec.emitter.semi_axes_m = {semi_axes_subject.x(), semi_axes_subject.z(), semi_axes_subject.y()};
  if (!o.head_mesh.empty()) {
    spec.emitter.mesh = fs::absolute(o.head_mesh);
    spec.emitter.world_from_mesh = world_from_rig.Matrix();
  }

  // One camera per station the session, the calibration and the strand stage's masks all have.
  std::vector<StationCamera> cams;
  for (const ManifestStation& ms : manifest.stations) {
    if (!ms.present) continue;
    const StationCalibration* st = rig.Station(ms.station_id);
    const fs::path mask = dir / ("mask-" + std::to_string(ms.station_id) + ".png");
    if (!st) {
      sum.notes.push_back("station " + std::to_string(ms.station_id) + " is not in the calibration; not rendered");
      continue;
    }
    if (!fs::exists(mask)) {
      sum.notes.push_back("station " + std::to_string(ms.station_id) + " has no " + mask.filename().string() + "; not rendered");
      continue;
    }
    StationCamera c;
    c.station_id = ms.station_id;
    c.calibration = st;
    c.render_k = ScaleIntrinsics(st->dslr, d.width_px);
    const RigidTransform dslr_from_station = st->dslr_from_rgb * st->rgb_from_depth;
    c.camera = BlenderCameraFromOpenCv(ms.station_id, st->dslr, world_from_rig * st->rig_from_station * dslr_from_station.Inverse(), d.width_px);
    cams.push_back(c);
  }
  if (cams.empty()) return FailedPrecondition(session.string() + ": no station has a capture, a calibration and a mask in " + dir.string());
  sum.width_px = cams.front().camera.width_px;
  sum.height_px = cams.front().camera.height_px;

  // §5.2.3: the hair colour, the mean RGB of the DSLR pixels in the hair masks.
  std::array<double, 3> rgb_sum{0, 0, 0};
  size_t hair_pixels = 0;
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string n = std::to_string(cams[i].station_id);
    HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.02 + 0.08 * double(i) / cams.size(), "hair colour from station " + n + "'s photo"));
    const fs::path jpg = session / StationFolder(cams[i].station_id) / "dslr.jpg";
    HAIR_ASSIGN_OR_RETURN(const MaskedColorSum cs, SumColorInMask(jpg, dir / ("mask-" + n + ".png")));
    for (int c = 0; c < 3; ++c) rgb_sum[c] += cs.rgb[c];
    hair_pixels += cs.pixels;
  }
  if (hair_pixels == 0) return FailedPrecondition("the hair masks in " + dir.string() + " are empty; there is no hair colour to render");
  for (int c = 0; c < 3; ++c) {
    sum.hair_rgb[c] = rgb_sum[c] / double(hair_pixels);
    spec.hair_rgb[c] = sum.hair_rgb[c] / 255.0;
  }

  // Two area lights above and in front (§5.2.2): front is toward station 1, Blender's -Y.
  const Eigen::Vector3d head = spec.emitter.centre_m;
  for (double side : {-1.0, 1.0}) spec.lights.push_back({head + Eigen::Vector3d(0.9 * side, -1.2, 0.9), head, 1.0, 120.0});

  // Outputs, first into a temporary folder in DIR.
  const fs::path tmp = dir / ".render.tmp";
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) return IoError("cannot create " + tmp.string() + ": " + ec.message());
  auto fail = [&](Status st) {
    std::error_code e;
    fs::remove_all(tmp, e);
    return st;
  };
  for (const StationCamera& c : cams) {
    const std::string n = std::to_string(c.station_id);
    spec.cameras.push_back(c.camera);
    spec.camera_outputs.push_back(tmp / ("render_station-" + n + ".png"));
    spec.silhouette_outputs.push_back(tmp / ("render_silhouette-" + n + ".png"));
  }
  spec.samples = d.samples;
  spec.children = d.children;
  spec.display_children = std::min(d.children, 10);
  spec.child_radius = o.child_radius;
  spec.strand_diameter_m = d.strand_diameter_m;
  spec.threads = o.threads;
  spec.blend = tmp / "scene.blend";
  spec.alembic = tmp / "strands.abc";
  spec.result_json = tmp / "blender_result.json";
  spec.simulate = o.simulate;
  spec.sim_frames = o.sim_frames;
  spec.sim_turn_deg = o.sim_turn_deg;
  spec.sim_width_px = o.sim_width_px;
  spec.sim_height_px = std::max(16, int(std::lround(double(o.sim_width_px) * sum.height_px / sum.width_px)));
  spec.sim_pivot_m = head;
  spec.sim_dir = tmp / "simulation";
  Result<std::string> spec_json = BlenderSceneSpecJson(spec);
  if (!spec_json.ok()) return fail(spec_json.status());
  if (Status st = WriteFileAtomic(tmp / "blender_scene.json", *spec_json); !st.ok()) return fail(st);

  // Blender. Its progress lines ("hair_scene: ...") move the bar from 0.1 to 0.9.
  const double expected = 3.0 + 2.0 * cams.size() + (o.simulate ? 2.0 : 0.0);
  double seen = 0;
  const fs::path log = dir / "blender.log";
  Result<ChildRun> run = RunChildProcess(
      o.blender_executable, {"-b", "--factory-startup", "-noaudio", "-P", script.string(), "--", "--spec", (tmp / "blender_scene.json").string()},
      log, [&](const std::string& line) {
        if (line.rfind("hair_scene: ", 0) != 0) return true;
        seen += 1;
        return ReportProgress(progress, 0.1 + 0.8 * std::min(1.0, seen / expected), "blender: " + line.substr(12));
      });
  if (!run.ok()) return fail(run.status());
  sum.blender_s = run->wall_s;
  if (run->exit_code != 0)
    return fail(Internal("Blender failed (exit " + std::to_string(run->exit_code) + "; the whole log is " + log.string() + "); its last lines:\n" +
                         LastLines(log, 15)));
  if (Result<std::string> text = ReadFileText(spec.result_json); text.ok()) {
    const json r = json::parse(*text, nullptr, false);
    if (r.is_object()) {
      sum.roots_moved = r.value("roots_moved", size_t(0));
      sum.roots_grown = r.value("roots_extended", size_t(0));
    }
  }
  if (sum.roots_grown)
    sum.notes.push_back(std::to_string(sum.roots_grown) + " of " + std::to_string(sum.guides) +
                        " guides start more than 1 cm from the emitter (the reconstruction lost their upper part); Blender grows them from the "
                        "scalp's nearest point");

  // Silhouettes against the masks; the DSLR's lens distortion onto the pinhole renders.
  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.9, "scoring the renders against the masks").WithContext("render"));
  std::vector<fs::path> beauty;
  for (size_t i = 0; i < cams.size(); ++i) {
    const StationCamera& c = cams[i];
    if (Status st = DistortRenderFile(spec.camera_outputs[i], c.render_k); !st.ok()) return fail(st);
    if (Status st = DistortRenderFile(spec.silhouette_outputs[i], c.render_k); !st.ok()) return fail(st);
    beauty.push_back(spec.camera_outputs[i]);
    Result<GrayMask> sil = ReadAlphaMask(spec.silhouette_outputs[i]);
    if (!sil.ok()) return fail(sil.status());
    Result<GrayMask> mask = ReadMaskResized(dir / ("mask-" + std::to_string(c.station_id) + ".png"), sil->width, sil->height);
    if (!mask.ok()) return fail(mask.status());
    Result<eval::MaskScore> score = eval::ScoreMask(sil->data, mask->data, sil->width, sil->height);
    if (!score.ok()) return fail(score.status());
    sum.stations.push_back({c.station_id, spec.camera_outputs[i].filename().string(), score->iou, score->precision, score->recall});
  }
  if (Status st = WriteSideBySide(beauty, tmp / "render.png"); !st.ok()) return fail(st);

  // Into DIR. Everything is complete in tmp; each rename is atomic.
  HAIR_RETURN_IF_ERROR(CheckCancel(progress, 0.95, "moving the outputs into place").WithContext("render"));
  std::vector<std::string> names{"scene.blend", "render.png", "blender_scene.json"};
  for (size_t i = 0; i < cams.size(); ++i) {
    names.push_back(spec.camera_outputs[i].filename().string());
    names.push_back(spec.silhouette_outputs[i].filename().string());
  }
  if (fs::exists(tmp / "strands.abc")) {
    names.push_back("strands.abc");
  } else {
    fs::remove(dir / "strands.abc", ec);
    sum.notes.push_back("strands.abc not written: this Blender was built without Alembic (bpy.app.alembic.supported is False)");
  }
  for (const std::string& n : names) {
    fs::rename(tmp / n, dir / n, ec);
    if (ec) return fail(IoError("cannot move " + (tmp / n).string() + " to " + (dir / n).string() + ": " + ec.message()));
    sum.files.push_back(n);
  }
  if (o.simulate) {
    fs::remove_all(dir / "simulation", ec);
    fs::rename(tmp / "simulation", dir / "simulation", ec);
    if (ec) return fail(IoError("cannot move the simulation frames into " + (dir / "simulation").string() + ": " + ec.message()));
    sum.files.push_back("simulation/");
  }
  sum.files.push_back("render.json");
  sum.files.push_back("blender.log");

  sum.termination = Termination::kConverged;
  sum.message = "Blender built and rendered the particle-hair scene";
  sum.time_s = sw.ElapsedS();
  json cameras = json::array();
  for (const StationCamera& c : cams)
    cameras.push_back({{"station", c.station_id},
                       {"lens_mm", c.camera.lens_mm},
                       {"sensor_width_mm", c.camera.sensor_width_mm},
                       {"sensor_fit", "HORIZONTAL"},
                       {"shift_x", c.camera.shift_x},
                       {"shift_y", c.camera.shift_y},
                       {"pixel_aspect", {c.camera.pixel_aspect_x, c.camera.pixel_aspect_y}},
                       {"world_from_camera", MatJson(c.camera.world_from_camera)}});
  json extra = json::parse(RenderSummaryJson(result));
  extra["frames"] = {{"blender_from_rig", MatJson(world_from_rig.Matrix())},
                     {"blender_from_subject", MatJson(BlenderFromSubject().Matrix())},
                     {"subject_from_rig", MatJson(subject_from_rig.Matrix())},
                     {"note",
                      "Blender's world (+Z up) = blender_from_subject * subject_from_rig * rig; the subject frame is the strand stage's "
                      "(+Y up, +Z toward station 1)"}};
  extra["cameras"] = cameras;
  extra["emitter"] = o.head_mesh.empty()
                         ? json{{"type", "skull ellipsoid shaped toward a head"},
                                {"centre_m", {head.x(), head.y(), head.z()}},
                                {"semi_axes_m", {spec.emitter.semi_axes_m.x(), spec.emitter.semi_axes_m.y(), spec.emitter.semi_axes_m.z()}}}
                         : json{{"type", "mesh"}, {"path", o.head_mesh.string()}};
  if (Status st = WriteFileAtomic(dir / "render.json", extra.dump(2) + "\n"); !st.ok()) return fail(st);
  fs::remove_all(tmp, ec);
  ReportProgress(progress, 1.0, "done");
  return result;
}

std::string RenderSummaryJson(const RenderSessionResult& r) {
  const RenderSessionSummary& s = r.summary;
  json stations = json::array();
  for (const StationRender& st : s.stations)
    stations.push_back({{"station", st.station_id}, {"image", st.image}, {"iou", st.iou}, {"precision", st.precision}, {"recall", st.recall}});
  return json{{"stage", "render"},
              {"termination", TerminationName(s.termination)},
              {"message", s.message},
              {"time_s", s.time_s},
              {"blender_s", s.blender_s},
              {"quality", s.quality},
              {"width_px", s.width_px},
              {"height_px", s.height_px},
              {"samples", s.samples},
              {"guides", s.guides},
              {"keys_per_guide", s.keys_per_guide},
              {"children_per_guide", s.children_per_guide},
              {"hair_rgb", {s.hair_rgb[0], s.hair_rgb[1], s.hair_rgb[2]}},
              {"roots_moved", s.roots_moved},
              {"roots_grown", s.roots_grown},
              {"stations", stations},
              {"files", s.files},
              {"notes", s.notes},
              {"summary", s.BriefReport()}}
      .dump(2);
}

}  // namespace hair::pipeline
