#include "server/pipeline/reconstruct.h"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <map>
#include <mutex>
#include <set>
#include <system_error>

#include "common/codec/image_codec.h"
#include "common/codec/jpeg_region.h"
#include "common/core/stopwatch.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "server/pipeline/reconstruct_stages.h"
#include "server/pipeline/stage_cache.h"

namespace hair::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

Status ReconstructOptions::Validate() const {
  if (session.empty()) return InvalidArgument("no session folder given; expected the hair session to reconstruct");
  if (calibration.empty()) return InvalidArgument("no rig calibration given; expected hair-calibrate's rig YAML");
  if (out_dir.empty()) return InvalidArgument("no output folder given; expected the reconstruction folder to write");
  if (quality != "preview" && quality != "full") return InvalidArgument("quality '" + quality + "'; expected 'preview' or 'full'");
  if (render_width_px != 0 && (render_width_px < 16 || render_width_px > 8192))
    return InvalidArgument("render_width_px " + std::to_string(render_width_px) + "; expected 0 (the quality's default) or 16..8192");
  if (samples != 0 && (samples < 1 || samples > 4096))
    return InvalidArgument("samples " + std::to_string(samples) + "; expected 0 (the quality's default) or 1..4096");
  if (render && blender_executable.empty()) return InvalidArgument("no Blender executable given; expected 'blender' or a path, or no render");
  HAIR_RETURN_IF_ERROR(fusion.Validate().WithContext("fusion options"));
  HAIR_RETURN_IF_ERROR(strands.Validate().WithContext("strand options"));
  return Status::Ok();
}

std::string ReconstructSummary::BriefReport() const {
  std::string s = StageSummary::BriefReport() + ": " + std::to_string(stages.size()) + " stages";
  if (!reused.empty()) s += ", " + std::to_string(reused.size()) + " reused";
  if (!failed_stage.empty()) s += ", stopped at " + failed_stage;
  return s;
}

std::vector<std::string> ReconstructStageNames(const ReconstructOptions& o) {
  std::vector<std::string> names;
  for (const StageSpec& s : ReconstructStages(o)) names.push_back(s.name);
  return names;
}

std::string ErrorStage(const Status& status) {
  const std::string& m = status.message();
  if (m.rfind("stage ", 0) != 0) return kValidateStage;
  const size_t colon = m.find(':', 6);
  return colon == std::string::npos ? std::string(kValidateStage) : m.substr(6, colon - 6);
}

namespace {

std::string NowUtc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Status StageError(const std::string& stage, const Status& s) {
  if (s.code() == StatusCode::kCancelled) return Cancelled("stage " + stage + ": cancelled");
  return Status(s.code(), "stage " + stage + ": " + s.message());
}

// A file's identity before a stage ran, to tell which files the stage wrote.
struct FileStamp {
  ino_t inode = 0;
  int64_t mtime_ns = 0;
  bool operator==(const FileStamp&) const = default;
};

std::optional<FileStamp> Stamp(const fs::path& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return std::nullopt;
  return FileStamp{st.st_ino, int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec};
}

bool IsControllerEntry(const fs::path& name) {
  const std::string n = name.filename().string();
  return n == ".cache" || n.rfind(".staging-", 0) == 0 || n.rfind(".failed-", 0) == 0 || n == "summary.json" || n.rfind("summary.json.", 0) == 0;
}

// Fills the staging folder with copies of the folder's top-level files, for a stage that reads
// and writes the reconstruction folder; returns their stamps.
Result<std::map<std::string, FileStamp>> StageIn(const fs::path& out_dir, const fs::path& staging) {
  std::map<std::string, FileStamp> stamps;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(out_dir, ec)) {
    if (IsControllerEntry(e.path()) || !e.is_regular_file()) continue;
    const fs::path to = staging / e.path().filename();
    fs::copy_file(e.path(), to, fs::copy_options::overwrite_existing, ec);
    if (ec) return IoError("cannot copy " + e.path().string() + " to " + to.string() + ": " + ec.message());
    if (auto s = Stamp(to)) stamps[e.path().filename().string()] = *s;
  }
  if (ec) return IoError("cannot list " + out_dir.string() + ": " + ec.message());
  return stamps;
}

// The files under staging that are new or were rewritten since StageIn, relative, sorted.
std::vector<std::string> WrittenFiles(const fs::path& staging, const std::map<std::string, FileStamp>& before) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(staging, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    const fs::path relative = fs::relative(it->path(), staging);
    if (IsControllerEntry(*relative.begin())) continue;
    const std::string rel = relative.generic_string();
    if (rel.size() > 4 && rel.compare(rel.size() - 4, 4, ".tmp") == 0) continue;
    auto b = before.find(rel);
    if (b != before.end() && Stamp(it->path()) == b->second) continue;
    out.push_back(rel);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Moves a successful stage's files from staging into the folder, drops the files its previous run
// wrote that this one did not, and records the cache entry.
Status Commit(const fs::path& out_dir, const fs::path& staging, StageCacheEntry entry, const std::vector<std::string>& written,
              const std::vector<std::string>& stale) {
  std::error_code ec;
  fs::remove(StageCachePath(out_dir, entry.stage), ec);
  for (const std::string& rel : written) {
    CachedOutput o;
    o.path = rel;
    HAIR_ASSIGN_OR_RETURN(o.sha256, Sha256File(staging / rel));
    o.size_bytes = fs::file_size(staging / rel, ec);
    const fs::path to = out_dir / rel;
    fs::create_directories(to.parent_path(), ec);
    fs::rename(staging / rel, to, ec);
    if (ec) return IoError("cannot move " + (staging / rel).string() + " to " + to.string() + ": " + ec.message());
    entry.outputs.push_back(std::move(o));
  }
  for (const std::string& rel : stale)
    if (std::find(written.begin(), written.end(), rel) == written.end()) fs::remove(out_dir / rel, ec);
  HAIR_RETURN_IF_ERROR(SyncDirectory(out_dir));
  fs::remove_all(staging, ec);
  return WriteStageCache(out_dir, entry);
}

}  // namespace

json ReconstructSummaryJson(const ReconstructOptions& o, const ReconstructSummary& s) {
  json stages = json::array();
  std::vector<std::string> outputs;
  for (const ReconstructStageReport& r : s.stages) {
    stages.push_back({{"name", r.name},
                      {"index", r.index},
                      {"reused", r.reused},
                      {"ran", r.ran},
                      {"key", r.key},
                      {"time_s", r.time_s},
                      {"run_time_s", r.run_time_s},
                      {"termination", TerminationName(r.termination)},
                      {"message", r.message},
                      {"why_rerun", r.why_rerun},
                      {"outputs", r.outputs},
                      {"summary", r.summary}});
    outputs.insert(outputs.end(), r.outputs.begin(), r.outputs.end());
  }
  std::sort(outputs.begin(), outputs.end());
  outputs.erase(std::unique(outputs.begin(), outputs.end()), outputs.end());
  return {{"tool", std::string("hair-reconstruct ") + HAIR_VERSION},
          {"created_utc", NowUtc()},
          {"session", fs::absolute(o.session).lexically_normal().string()},
          {"calibration", fs::absolute(o.calibration).lexically_normal().string()},
          {"out", fs::absolute(o.out_dir).lexically_normal().string()},
          {"options", ControllerOptionsJson(o)},
          {"ok", s.failed_stage.empty()},
          {"termination", TerminationName(s.termination)},
          {"message", s.message},
          {"failed_stage", s.failed_stage},
          {"stages", stages},
          {"reused", s.reused},
          {"total_time_s", s.time_s},
          {"time_s", s.time_s},
          {"outputs", outputs}};
}

Result<ReconstructResult> Reconstruct(const ReconstructOptions& given, const ReconstructObserver& observer) {
  Stopwatch total;
  // Absolute paths: Blender and the stages' logs name files wherever they run from.
  ReconstructOptions options = given;
  for (fs::path* p : {&options.session, &options.calibration, &options.out_dir, &options.annotations, &options.truth_dir, &options.face_cascade})
    if (!p->empty()) *p = fs::absolute(*p).lexically_normal();
  if (Status v = options.Validate(); !v.ok()) return StageError(kValidateStage, v);
  auto inputs = ValidateReconstructInputs(options);
  if (!inputs.ok()) return StageError(kValidateStage, inputs.status());
  const std::vector<StageSpec> stages = ReconstructStages(options);
  // The stages' weights in the overall fraction, by how long they take.
  std::vector<double> start(stages.size() + 1, 0.0);
  double weight_sum = 0;
  for (const StageSpec& s : stages) weight_sum += s.weight;
  for (size_t i = 0; i < stages.size(); ++i) start[i + 1] = start[i] + stages[i].weight / weight_sum;

  const fs::path out = options.out_dir;
  std::error_code ec;
  fs::create_directories(out / ".cache", ec);
  if (ec) return StageError(kValidateStage, IoError("cannot create " + (out / ".cache").string() + ": " + ec.message()));

  ReconstructResult result;
  result.out_dir = out;
  result.summary_path = out / "summary.json";
  ReconstructSummary& sum = result.summary;
  Status failure = Status::Ok();
  std::string upstream_key;
  bool rerun_rest = options.force, dropped_absent = false;
  const int count = int(stages.size());
  // A stage's start, reuse or end, to the observer.
  auto tell_stage = [&](const std::string& stage, int index, const char* state, double time_s) {
    if (!observer.on_stage) return;
    ReconstructEvent e;
    e.kind = ReconstructEventKind::kStage;
    e.stage = stage;
    e.index = index;
    e.count = count;
    e.state = state;
    e.time_s = time_s;
    observer.on_stage(e);
  };
  for (size_t i = 0; i < stages.size(); ++i) {
    const StageSpec& spec = stages[i];
    ReconstructStageReport rep;
    rep.name = spec.name;
    rep.index = int(i) + 1;
    Stopwatch sw;
    auto stage_json = spec.inputs(*inputs);
    if (!stage_json.ok()) {
      failure = StageError(spec.name, stage_json.status());
      sum.failed_stage = spec.name;
      sum.stages.push_back(rep);
      break;
    }
    rep.key = StageCacheKey(spec.name, upstream_key, *stage_json, spec.options);
    upstream_key = rep.key;

    // Reuse when nothing before it reran, the key is the same and the outputs are intact.
    auto cached = ReadStageCache(out, spec.name);
    if (options.force) {
      rep.why_rerun = "--force";
    } else if (rerun_rest) {
      rep.why_rerun = "a stage before it ran";
    } else if (!cached.ok()) {
      rep.why_rerun = cached.status().code() == StatusCode::kNotFound ? "no cache entry" : cached.status().message();
    } else if (cached->key != rep.key) {
      rep.why_rerun = "its inputs or options changed";
    } else if (std::string bad = CheckCachedOutputs(out, *cached); !bad.empty()) {
      rep.why_rerun = "an output changed: " + bad;
    }
    if (rep.why_rerun.empty()) {
      rep.reused = rep.ran = true;
      rep.termination = ParseTermination(cached->termination);
      rep.message = cached->message;
      rep.summary = cached->summary;
      rep.run_time_s = cached->time_s;
      for (const CachedOutput& o : cached->outputs) rep.outputs.push_back(o.path);
      rep.time_s = sw.ElapsedS();
      sum.reused.push_back(spec.name);
      tell_stage(spec.name, rep.index, "reused", rep.time_s);
      sum.stages.push_back(std::move(rep));
      continue;
    }
    rerun_rest = true;

    tell_stage(spec.name, rep.index, "running", 0);
    std::mutex progress_mutex;
    bool cancelled = false;
    const StageProgress progress = [&](double fraction, const std::string& step) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      if (cancelled) return false;
      fraction = std::clamp(fraction, 0.0, 1.0);
      if (observer.on_progress) {
        ReconstructEvent e;
        e.kind = ReconstructEventKind::kProgress;
        e.stage = spec.name;
        e.fraction = fraction;
        e.overall = start[i] + (start[i + 1] - start[i]) * fraction;
        e.step = step;
        if (!observer.on_progress(e)) cancelled = true;
      }
      return !cancelled;
    };

    const fs::path staging = out / (".staging-" + spec.name);
    fs::remove_all(staging, ec);
    fs::create_directories(staging, ec);
    Status st = ec ? IoError("cannot create " + staging.string() + ": " + ec.message()) : Status::Ok();
    std::map<std::string, FileStamp> before;
    if (st.ok() && spec.reads_folder) {
      auto b = StageIn(out, staging);
      if (b.ok())
        before = std::move(*b);
      else
        st = b.status();
    }
    if (st.ok() && spec.reads_summary) {
      ReconstructSummary so_far = sum;
      so_far.time_s = total.ElapsedS();
      so_far.message = "stage " + spec.name + " is running";
      st = WriteFileAtomic(staging / "summary.json", ReconstructSummaryJson(options, so_far).dump(2) + "\n");
    }
    StageOutcome outcome;
    if (st.ok() && !progress(0, "starting")) st = Cancelled("cancelled before it started");
    if (st.ok()) {
      auto r = spec.run(*inputs, staging, progress);
      if (r.ok())
        outcome = std::move(*r);
      else
        st = r.status();
    }
    if (st.ok() && cancelled) st = Cancelled("cancelled");
    if (st.ok()) {
      StageCacheEntry entry;
      entry.stage = spec.name;
      entry.key = rep.key;
      entry.summary = outcome.summary;
      entry.termination = TerminationName(outcome.termination);
      entry.message = outcome.message;
      entry.time_s = sw.ElapsedS();
      entry.created_utc = NowUtc();
      std::vector<std::string> stale;
      if (cached.ok())
        for (const CachedOutput& o : cached->outputs) stale.push_back(o.path);
      const std::vector<std::string> written = WrittenFiles(staging, before);
      st = Commit(out, staging, entry, written, stale);
      rep.outputs = written;
      // The first stage to rerun makes the outputs of stages this run leaves out (render under
      // --no-render, accuracy without --truth) stale: they go, with their cache entries.
      if (st.ok() && !dropped_absent) {
        dropped_absent = true;
        for (const std::string& name : AllReconstructStageNames()) {
          if (std::any_of(stages.begin(), stages.end(), [&](const StageSpec& x) { return x.name == name; })) continue;
          auto old = ReadStageCache(out, name);
          if (!old.ok()) continue;
          for (const CachedOutput& f : old->outputs) fs::remove(out / f.path, ec);
          fs::remove(StageCachePath(out, name), ec);
        }
      }
    }
    // A failed stage's staging folder stays as DIR/.failed-<stage> for its logs (the next run of
    // the stage removes it); nothing of it reaches the folder itself.
    const fs::path failed = out / (".failed-" + spec.name);
    fs::remove_all(failed, ec);
    if (!st.ok() && st.code() != StatusCode::kCancelled && fs::exists(staging, ec)) {
      fs::rename(staging, failed, ec);
      std::string m = st.message();
      for (size_t at; (at = m.find(staging.string())) != std::string::npos;) m.replace(at, staging.string().size(), failed.string());
      st = Status(st.code(), m);
    }
    fs::remove_all(staging, ec);
    rep.time_s = rep.run_time_s = sw.ElapsedS();
    if (!st.ok()) {
      rep.termination = Termination::kFailed;
      rep.message = st.message();
      rep.outputs.clear();
      failure = StageError(spec.name, st);
      sum.failed_stage = spec.name;
      sum.stages.push_back(std::move(rep));
      break;
    }
    rep.ran = true;
    rep.termination = outcome.termination;
    rep.message = outcome.message;
    rep.summary = outcome.summary;
    tell_stage(spec.name, rep.index, "done", rep.time_s);
    sum.stages.push_back(std::move(rep));
  }
  // The stages after a failure, listed as not run.
  for (size_t i = sum.stages.size(); i < stages.size(); ++i) {
    ReconstructStageReport rep;
    rep.name = stages[i].name;
    rep.index = int(i) + 1;
    rep.message = "not run: stage " + sum.failed_stage + " did not finish";
    sum.stages.push_back(std::move(rep));
  }
  sum.time_s = total.ElapsedS();
  if (failure.ok()) {
    sum.termination = Termination::kConverged;
    sum.message = sum.reused.size() == stages.size() ? "every stage reused from the cache" : "every stage finished";
  } else {
    sum.termination = Termination::kFailed;
    sum.message = failure.message();
  }
  const Status w = WriteFileAtomic(result.summary_path, ReconstructSummaryJson(options, sum).dump(2) + "\n");
  if (!failure.ok()) return failure;
  if (!w.ok()) return StageError("summary", w);
  return result;
}

}  // namespace hair::pipeline
