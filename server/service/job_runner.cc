#include "server/service/job_runner.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "common/core/clock.h"
#include "common/io/file_util.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "server/service/reconstruct_job.h"

namespace hair::service {
namespace {

bool PlainName(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; });
}

}  // namespace

Status JobRunnerOptions::Validate() const {
  if (!(cancel_grace_s >= 0.1 && cancel_grace_s <= 600)) return InvalidArgument("cancel_grace_s must be 0.1..600");
  return Status::Ok();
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

// A job's state, written by the worker and read by the serving thread under mu.
struct JobRunner::Job {
  std::string id;
  mutable std::mutex mu;
  net::JobProgress progress;
  std::atomic<bool> cancel{false};
  std::function<void(Job&)> work;  // run on the worker; sets the job's end state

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

// The jobs waiting for the worker, and the worker itself.
struct JobRunner::Queue {
  std::mutex mu;
  std::condition_variable wake;
  std::deque<Job*> waiting;
  bool stopping = false;
  std::thread worker;
};

JobRunner::JobRunner(const JobRunnerOptions& options, CalibrateRigFn calibrate)
    : options_(options), calibrate_(std::move(calibrate)), queue_(std::make_unique<Queue>()) {
  queue_->worker = std::thread([this] { Work(); });
}

JobRunner::~JobRunner() {
  {
    std::lock_guard<std::mutex> l(queue_->mu);
    queue_->stopping = true;
    for (Job* j : queue_->waiting) j->Set(net::JobState::kCancelled, "cancelled", 0, "the server stopped before the job started");
    queue_->waiting.clear();
  }
  for (auto& [id, j] : jobs_) j->cancel = true;
  queue_->wake.notify_all();
  queue_->worker.join();
}

void JobRunner::Work() {
  for (;;) {
    Job* j = nullptr;
    {
      std::unique_lock<std::mutex> l(queue_->mu);
      queue_->wake.wait(l, [this] { return queue_->stopping || !queue_->waiting.empty(); });
      if (queue_->stopping) return;
      j = queue_->waiting.front();
      queue_->waiting.pop_front();
    }
    if (j->cancel) {
      j->Set(net::JobState::kCancelled, "cancelled", 0, "cancelled before it started");
      continue;
    }
    spdlog::info("job {}: started", j->id);
    j->Set(net::JobState::kRunning, "starting", 0);
    j->work(*j);
  }
}

Result<net::JobStarted> JobRunner::Enqueue(std::unique_ptr<Job> job) {
  Job* j = job.get();
  size_t running = 0;
  for (const auto& [id, other] : jobs_) running += other->Snapshot().state == net::JobState::kRunning;
  {
    std::lock_guard<std::mutex> l(queue_->mu);
    // The job's progress is written before the worker can take the job: once it is queued only
    // Job::Set writes it, under the job's mutex (ThreadSanitizer found the stage written here
    // after the push, racing the worker's first Set).
    const size_t ahead = queue_->waiting.size() + running;
    j->progress.job_id = j->id;
    j->progress.state = net::JobState::kQueued;
    j->progress.stage = ahead == 0 ? "queued" : "queued behind " + std::to_string(ahead) + (ahead == 1 ? " job" : " jobs");
    queue_->waiting.push_back(j);
  }
  jobs_.emplace(j->id, std::move(job));
  order_.push_back(j);
  queue_->wake.notify_one();
  return net::JobStarted{j->id};
}

namespace {

// The calibration sessions a request names, as folders of the store.
Result<std::vector<std::filesystem::path>> CalibrationSessionDirs(const std::filesystem::path& session_root, const std::vector<std::string>& names) {
  std::vector<std::filesystem::path> dirs;
  for (const auto& name : names) {
    if (!PlainName(name)) return InvalidArgument("session '" + name + "': give the session's name as hairctl sessions lists it, not a path");
    HAIR_ASSIGN_OR_RETURN(const std::filesystem::path dir, PathInside(session_root, name, "session"));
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
  HAIR_ASSIGN_OR_RETURN(std::vector<std::filesystem::path> dirs, CalibrationSessionDirs(options_.session_root, req.sessions));
  HAIR_ASSIGN_OR_RETURN(std::filesystem::path dest, RigDestination(options_.calibration_root, req.output_name, wall_ns));
  if (!calibrate_) return FailedPrecondition("this server runs no calibration jobs: it was started without the rig calibration");
  const std::string result = std::filesystem::absolute(dest).string();
  for (Job* other : order_) {
    const net::JobProgress p = other->Snapshot();
    if (!net::IsFinished(p.state) && p.result_path == result)
      return FailedPrecondition("job " + p.job_id + " is to write " + result + "; choose another --name");
  }
  auto job = std::make_unique<Job>();
  job->id = "calibrate-" + std::to_string(++counter_);
  job->progress.result_path = result;
  spdlog::info("job {}: calibrating from {} sessions into {}", job->id, dirs.size(), dest.string());
  job->work = [dirs, dest, calibrate = calibrate_](Job& j) {
    auto fail = [&j](const Status& st) {
      const bool cancelled = st.code() == StatusCode::kCancelled;
      j.Set(cancelled ? net::JobState::kCancelled : net::JobState::kFailed, cancelled ? "cancelled" : "failed", 1, st.ToString());
      spdlog::warn("job {}: {}", j.id, st.ToString());
    };
    auto r = calibrate(dirs, [&j](const std::string& stage, double fraction) {
      j.Set(net::JobState::kRunning, stage, fraction);
      return !j.cancel;
    });
    if (!r.ok()) return fail(r.status());
    if (Status st = WriteRigIntoStore(dest, r->rig); !st.ok()) return fail(st);
    j.Set(net::JobState::kSucceeded, "done", 1, r->summary);
    spdlog::info("job {}: wrote {}", j.id, dest.string());
  };
  return Enqueue(std::move(job));
}

Result<std::filesystem::path> RigInStore(const std::filesystem::path& calibration_root, const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> rigs;
  for (const auto& e : fs::directory_iterator(calibration_root, ec)) {
    const std::string f = e.path().filename().string();
    if (e.is_regular_file() && f[0] != '.' && e.path().extension() == ".yaml") rigs.push_back(e.path());
  }
  std::sort(rigs.begin(), rigs.end());
  if (rigs.empty())
    return FailedPrecondition("no rig in the calibration store " + calibration_root.string() +
                              ": run hairctl calibrate first, or put a rig file there and give --calibration NAME");
  if (name.empty()) {
    // The newest by its time on disk; between rigs of one second, the last by name (rig-<UTC> names sort by time).
    auto newest = rigs.front();
    for (const auto& r : rigs)
      if (fs::last_write_time(r, ec) >= fs::last_write_time(newest, ec)) newest = r;
    return newest;
  }
  std::string stem = name;
  if (stem.size() > 5 && stem.ends_with(".yaml")) stem.resize(stem.size() - 5);
  if (!PlainName(stem)) return InvalidArgument("calibration '" + name + "': give the rig's name in the server's calibration store, not a path");
  const fs::path rig = calibration_root / (stem + ".yaml");
  if (std::find(rigs.begin(), rigs.end(), rig) != rigs.end()) return rig;
  std::string held;
  for (const auto& r : rigs) held += (held.empty() ? "" : ", ") + r.stem().string();
  return NotFound("rig '" + stem + "' is not in the calibration store " + calibration_root.string() + " (it holds " + held + ")");
}

Result<net::JobStarted> JobRunner::StartReconstruction(const net::ReconstructRequest& req) {
  namespace fs = std::filesystem;
  if (req.session.empty()) return InvalidArgument("reconstruct needs a hair session (hairctl sessions lists them)");
  if (!PlainName(req.session))
    return InvalidArgument("session '" + req.session + "': give the session's name as hairctl sessions lists it, not a path");
  HAIR_ASSIGN_OR_RETURN(const fs::path in_store, PathInside(options_.session_root, req.session, "session"));
  const fs::path session = fs::absolute(in_store);
  auto man = ReadManifest(session);
  if (!man.ok()) return NotFound("session '" + req.session + "' is not in the store: " + man.status().message());
  if (man->IsCalibration())
    return InvalidArgument("session '" + req.session + "' is a calibration session, not a hair session (hairctl calibrate takes it)");
  HAIR_ASSIGN_OR_RETURN(fs::path rig, RigInStore(options_.calibration_root, req.calibration));
  ReconstructProcessOptions po;
  po.executable = options_.reconstruct_executable.empty() ? DefaultReconstructExecutable() : options_.reconstruct_executable;
  if (po.executable.empty()) return FailedPrecondition("no hair-reconstruct beside hair-server or on PATH; start hair-server with --reconstruct-exe");
  const fs::path out = fs::absolute(options_.reconstruction_root / req.session);
  po.log_path = out.string() + ".log";
  po.cancel_grace_s = options_.cancel_grace_s;
  po.args = {session.string(), "--calibration", fs::absolute(rig).string(), "--out", out.string(), "--json"};
  if (req.with_annotations) {
    HAIR_ASSIGN_OR_RETURN(const fs::path annotation_file, PathInside(options_.annotation_root, req.session + ".json", "annotations"));
    const fs::path annotations = fs::absolute(annotation_file);
    std::error_code ec;
    if (!fs::exists(annotations, ec))
      return NotFound("session '" + req.session + "' has no annotations in " + options_.annotation_root.string() +
                      " (draw and save them in the web console's annotation tool)");
    po.args.insert(po.args.end(), {"--annotations", annotations.string()});
  }
  po.args.insert(po.args.end(), options_.reconstruct_args.begin(), options_.reconstruct_args.end());
  HAIR_RETURN_IF_ERROR(po.Validate());
  auto job = std::make_unique<Job>();
  job->id = "reconstruct-" + std::to_string(++counter_);
  job->progress.result_path = out.string();
  spdlog::info("job {}: reconstructing {} with {}{} into {}", job->id, req.session, rig.string(),
               req.with_annotations ? " and the operator's annotations" : "", out.string());
  job->work = [po, out](Job& j) {
    std::error_code ec;
    fs::create_directories(out.parent_path(), ec);
    ReconstructProgress shown;
    auto r = RunReconstructProcess(
        po, j.cancel,
        [&](const ReconstructEvent& e) {
          shown = ApplyReconstructEvent(shown, e);
          if (e.kind == ReconstructEventKind::kStage || e.kind == ReconstructEventKind::kProgress)
            j.Set(net::JobState::kRunning, shown.stage, shown.fraction, shown.message);
        },
        [&j](const std::string& line, const Status& why) {
          spdlog::warn("job {}: ignored a line from hair-reconstruct ({}): {}", j.id, why.message(), line.substr(0, 200));
        });
    if (!r.ok()) {
      j.Set(net::JobState::kFailed, "starting", shown.fraction, r.status().message());
      spdlog::warn("job {}: {}", j.id, r.status().message());
      return;
    }
    switch (r->end) {
      case ReconstructOutcome::End::kDone: {
        std::string reused;
        for (const auto& s : r->reused) reused += (reused.empty() ? "" : ", ") + s;
        char line[120];
        std::snprintf(line, sizeof line, "reconstructed in %.1f s; ", r->time_s);
        j.Set(net::JobState::kSucceeded, "done", 1,
              line + (reused.empty() ? std::string("no stage reused") : "reused " + reused) + "; summary " + (out / "summary.json").string() + "\n");
        spdlog::info("job {}: wrote {} in {:.1f} s", j.id, out.string(), r->time_s);
        break;
      }
      case ReconstructOutcome::End::kFailed:
        j.Set(net::JobState::kFailed, r->stage.empty() ? "starting" : r->stage, shown.fraction, r->message);
        spdlog::warn("job {}: failed in {}: {}", j.id, r->stage, r->message);
        break;
      case ReconstructOutcome::End::kCancelled:
        j.Set(net::JobState::kCancelled, r->stage.empty() ? "cancelled" : r->stage, shown.fraction,
              "cancelled" + (r->message.empty() ? std::string() : ": " + r->message));
        spdlog::info("job {}: cancelled in {}", j.id, r->stage);
        break;
    }
  };
  return Enqueue(std::move(job));
}

Result<net::JobProgress> JobRunner::Progress(const std::string& job_id) const {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFound("no job '" + job_id + "' on this server (jobs do not outlive a server restart)");
  return it->second->Snapshot();
}

net::ListJobsReply JobRunner::List() const {
  net::ListJobsReply r;
  for (const Job* j : order_) r.jobs.push_back(j->Snapshot());
  return r;
}

Result<net::JobProgress> JobRunner::Cancel(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return Progress(job_id);
  Job* j = it->second.get();
  j->cancel = true;
  bool was_waiting = false;
  {
    std::lock_guard<std::mutex> l(queue_->mu);
    auto at = std::find(queue_->waiting.begin(), queue_->waiting.end(), j);
    if (at != queue_->waiting.end()) queue_->waiting.erase(at), was_waiting = true;
  }
  if (was_waiting) {
    j->Set(net::JobState::kCancelled, "cancelled", 0, "cancelled while queued; it never started");
    spdlog::info("job {}: cancelled while queued", j->id);
  }
  return j->Snapshot();
}

}  // namespace hair::service
