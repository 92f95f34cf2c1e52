#include "server/service/job_runner.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <mutex>
#include <thread>

#include "common/core/clock.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "server/calib/rig.h"
#include "server/pipeline/calibration_inputs.h"

namespace hair::service {
namespace {

bool PlainName(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; });
}

}  // namespace

Status JobRunnerOptions::Validate() const {
  if (board_search_threads < 1 || board_search_threads > 64) return InvalidArgument("board_search_threads must be 1..64");
  return Status::Ok();
}

Result<RigCalibrationOutput> CalibrateRigFromSessions(const std::vector<std::filesystem::path>& sessions, int threads, const JobReporter& report) {
  report("finding the boards", 0);
  calib::RigCalibrationOptions ro;
  auto obs = pipeline::LoadRigObservations(sessions, ro.board, threads, [&report](size_t done, size_t total) {
    return report("finding the boards (" + std::to_string(done) + " of " + std::to_string(total) + " images)", 0.8 * double(done) / double(total));
  });
  if (!obs.ok()) return obs.status();
  ro.progress = [&report, fraction = 0.8](const std::string& step) mutable { return report(step, fraction += 0.04); };
  HAIR_ASSIGN_OR_RETURN(calib::RigCalibrationResult r, calib::CalibrateRig(ro, *obs));
  // A calibration that did not converge is the report's to say; the job fails with it.
  if (!r.report.converged()) return FailedPrecondition(r.report.message);
  RigCalibrationOutput out;
  out.rig = std::move(r.rig);
  out.rig.created_utc = UtcIso8601(WallClockNs());
  out.summary = r.report.BriefReport();
  for (const auto& s : r.report.steps) out.summary += "- " + s + "\n";
  return out;
}

Status WriteRigIntoStore(const std::filesystem::path& dest, const RigCalibration& rig) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dest, ec)) return FailedPrecondition(dest.string() + " already exists; choose another --name");
  const fs::path dir = dest.parent_path().empty() ? fs::path(".") : dest.parent_path();
  fs::create_directories(dir, ec);
  const fs::path tmp = dir / ("." + dest.stem().string() + ".partial.yaml");
  HAIR_RETURN_IF_ERROR(WriteRigCalibration(tmp, rig));
  fs::create_hard_link(tmp, dest, ec);  // fails, rather than replaces, when dest has appeared meanwhile
  std::error_code ignored;
  fs::remove(tmp, ignored);
  if (ec) return IoError("cannot move " + tmp.string() + " to " + dest.string() + ": " + ec.message());
  return SyncDirectory(dir);
}

// A job's state, written by its thread and read by the serving thread under mu.
struct JobRunner::Job {
  std::string id;
  mutable std::mutex mu;
  net::JobProgress progress;
  std::atomic<bool> cancel{false};
  std::thread thread;

  void Set(net::JobState state, const std::string& stage, double fraction, const std::string& message = {}) {
    std::lock_guard<std::mutex> l(mu);
    progress.state = state, progress.stage = stage, progress.fraction = fraction;
    if (!message.empty()) progress.message = message;
  }
  net::JobProgress Snapshot() const {
    std::lock_guard<std::mutex> l(mu);
    return progress;
  }
};

JobRunner::JobRunner(const JobRunnerOptions& options, CalibrateRigFn calibrate) : options_(options), calibrate_(std::move(calibrate)) {
  if (!calibrate_) {
    const int threads = options_.board_search_threads;
    calibrate_ = [threads](const std::vector<std::filesystem::path>& sessions, const JobReporter& report) {
      return CalibrateRigFromSessions(sessions, threads, report);
    };
  }
}

JobRunner::~JobRunner() {
  for (auto& [id, j] : jobs_) j->cancel = true;
  for (auto& [id, j] : jobs_)
    if (j->thread.joinable()) j->thread.join();
}

namespace {

// The calibration sessions a request names, as folders of the store.
Result<std::vector<std::filesystem::path>> CalibrationSessionDirs(const std::filesystem::path& session_root, const std::vector<std::string>& names) {
  std::vector<std::filesystem::path> dirs;
  for (const auto& name : names) {
    if (!PlainName(name)) return InvalidArgument("session '" + name + "': give the session's name as hairctl sessions lists it, not a path");
    const auto dir = session_root / name;
    auto man = ReadManifest(dir);
    if (!man.ok()) return NotFound("session '" + name + "' is not in the store: " + man.status().message());
    if (!man->IsCalibration()) return InvalidArgument("session '" + name + "' is a hair session, not a calibration session");
    dirs.push_back(dir);
  }
  return dirs;
}

// <calibration_root>/<name>.yaml for the output name asked for (rig-<UTC> by default), not yet taken.
Result<std::filesystem::path> RigDestination(const std::filesystem::path& calibration_root, const std::string& output_name, int64_t wall_ns) {
  std::string out = output_name.empty() ? "rig-" + UtcIso8601(wall_ns) : output_name;
  std::replace(out.begin(), out.end(), ':', '-');
  if (out.size() > 5 && out.ends_with(".yaml")) out.resize(out.size() - 5);
  if (!PlainName(out)) return InvalidArgument("output name '" + output_name + "': use letters, digits, '.', '-' and '_'");
  const auto dest = calibration_root / (out + ".yaml");
  if (std::filesystem::exists(dest)) return FailedPrecondition(dest.string() + " already exists; choose another --name");
  return dest;
}

}  // namespace

Result<net::JobStarted> JobRunner::StartCalibration(const net::CalibrateRequest& req, int64_t wall_ns) {
  if (req.sessions.empty()) return InvalidArgument("calibrate needs at least one calibration session (hairctl sessions lists them)");
  for (const auto& [id, j] : jobs_)
    if (!net::IsFinished(j->Snapshot().state)) return FailedPrecondition("calibration job " + id + " is still running; wait for it or cancel it");
  HAIR_ASSIGN_OR_RETURN(std::vector<std::filesystem::path> dirs, CalibrationSessionDirs(options_.session_root, req.sessions));
  HAIR_ASSIGN_OR_RETURN(std::filesystem::path dest, RigDestination(options_.calibration_root, req.output_name, wall_ns));
  auto job = std::make_unique<Job>();
  Job* j = job.get();
  j->id = "calibrate-" + std::to_string(++counter_);
  j->progress.job_id = j->id;
  j->progress.state = net::JobState::kQueued;
  j->progress.result_path = std::filesystem::absolute(dest).string();
  spdlog::info("job {}: calibrating from {} sessions into {}", j->id, dirs.size(), dest.string());
  j->thread = std::thread([j, dirs, dest, calibrate = calibrate_] {
    auto fail = [j](const Status& st) {
      const bool cancelled = st.code() == StatusCode::kCancelled;
      j->Set(cancelled ? net::JobState::kCancelled : net::JobState::kFailed, cancelled ? "cancelled" : "failed", 1, st.ToString());
      spdlog::warn("job {}: {}", j->id, st.ToString());
    };
    auto r = calibrate(dirs, [j](const std::string& stage, double fraction) {
      j->Set(net::JobState::kRunning, stage, fraction);
      return !j->cancel;
    });
    if (!r.ok()) return fail(r.status());
    if (Status st = WriteRigIntoStore(dest, r->rig); !st.ok()) return fail(st);
    j->Set(net::JobState::kSucceeded, "done", 1, r->summary);
    spdlog::info("job {}: wrote {}", j->id, dest.string());
  });
  net::JobStarted started{j->id};
  jobs_.emplace(j->id, std::move(job));
  return started;
}

Result<net::JobProgress> JobRunner::Progress(const std::string& job_id) const {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFound("no job '" + job_id + "' on this server (jobs do not outlive a server restart)");
  return it->second->Snapshot();
}

Result<net::JobProgress> JobRunner::Cancel(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it != jobs_.end()) it->second->cancel = true;
  return Progress(job_id);
}

}  // namespace hair::service
