// Background jobs of hair-server (DESIGN §1): a calibrate job runs the rig calibration over
// sessions of the store and writes its rig file into the calibration store atomically and never
// over an existing one; a reconstruct job runs hair-reconstruct on a hair session as a child
// process (reconstruct_job.h). Jobs report their stage and progress and can be cancelled. They
// queue: one worker thread runs one job at a time (the rig's server has two cores), in the order
// they were started. The serving thread starts jobs and reads their progress; only the worker
// runs the work.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/io/rig_calibration.h"
#include "common/net/messages.h"

namespace hair::service {

struct JobRunnerOptions {
  // The session store the calibration sessions are read from.
  std::filesystem::path session_root = "sessions";
  // The calibration store: calibrate jobs write <name>.yaml here, never over an existing file.
  std::filesystem::path calibration_root = "calibrations";
  // Where reconstruct jobs write: <reconstruction_root>/<session>/, the child's stderr in <session>.log beside it.
  std::filesystem::path reconstruction_root = "reconstructions";
  // The hair-reconstruct reconstruct jobs run; empty: the one beside this executable, else on PATH.
  std::filesystem::path reconstruct_executable;
  // Arguments added after the job's own (e.g. --quality preview --no-render).
  std::vector<std::string> reconstruct_args;
  // How long a cancelled reconstruct has between SIGTERM and SIGKILL, s (0.1..600).
  double cancel_grace_s = 5;
  // The annotation store: <annotation_root>/<session>.json, the operator's strands of a session
  // (beside the session store; the web console writes them).
  std::filesystem::path annotation_root = "annotations";
  Status Validate() const;
};

// Hears a job's stage and how far it is (0..1); returns false when the job is to stop.
using JobReporter = std::function<bool(const std::string& stage, double fraction)>;

struct RigCalibrationOutput {
  RigCalibration rig;
  std::string summary;  // the report a person reads: BriefReport and the steps that ran
};

// The work of a calibrate job: the rig from calibration session folders. A cancelled run
// returns a kCancelled status.
using CalibrateRigFn = std::function<Result<RigCalibrationOutput>(const std::vector<std::filesystem::path>& sessions, const JobReporter& report)>;

// The calibration itself is rig_calibration_job.h's (its own library, so that the service's
// message handling builds without the calibration and its PCL and Ceres).

// Writes rig to dest through a hidden temporary beside it, then links it to its name, so the
// store never holds half a file and an existing file is never replaced.
Status WriteRigIntoStore(const std::filesystem::path& dest, const RigCalibration& rig);

class JobRunner {
 public:
  // calibrate: the work of calibrate jobs (RigCalibrationWork in hair-server); empty: calibrate
  // requests are refused.
  explicit JobRunner(const JobRunnerOptions& options = {}, CalibrateRigFn calibrate = {});
  // Cancels the jobs still running and waits for them.
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  // Checks the request against the store at once (sessions by name, calibration sessions only,
  // the output name free and not that of a job still to finish), then queues the job.
  // wall_ns names the rig when the request gives no output name.
  Result<net::JobStarted> StartCalibration(const net::CalibrateRequest& request, int64_t wall_ns);
  // Checks the request at once (a hair session of the store; a rig of the calibration store by
  // name, or the newest there; a hair-reconstruct to run), then queues the job: hair-reconstruct
  // <session> --calibration <rig> --out <reconstruction_root>/<session> --json.
  Result<net::JobStarted> StartReconstruction(const net::ReconstructRequest& request);
  Result<net::JobProgress> Progress(const std::string& job_id) const;
  // Every job, in the order they were started.
  net::ListJobsReply List() const;
  // Asks the job to stop (a queued job leaves the queue, cancelled); returns its progress then.
  Result<net::JobProgress> Cancel(const std::string& job_id);

 private:
  struct Job;
  Result<net::JobStarted> Enqueue(std::unique_ptr<Job> job);
  void Work();
  JobRunnerOptions options_;
  CalibrateRigFn calibrate_;
  std::map<std::string, std::unique_ptr<Job>> jobs_;
  std::vector<Job*> order_;
  uint64_t counter_ = 0;
  struct Queue;
  std::unique_ptr<Queue> queue_;
};

// The rig file a reconstruct job uses: <calibration_root>/<name>.yaml (".yaml" may be given), or
// with an empty name the newest rig there. None is an error that says how to make one.
Result<std::filesystem::path> RigInStore(const std::filesystem::path& calibration_root, const std::string& name);

}  // namespace hair::service
