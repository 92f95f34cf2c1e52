// Background jobs of hair-server (DESIGN §1): a calibrate job runs the rig calibration over
// sessions of the store on its own thread, reports its stage and progress, can be cancelled,
// and writes its rig file into the calibration store atomically and never over an existing one.
// The serving thread starts jobs and reads their progress; only the job's thread runs the work.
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
  // Threads a calibrate job searches the images for boards with (1..64).
  int board_search_threads = 2;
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

// The calibration itself: boards found in the sessions (80 % of the progress), then the rig
// calibration's steps. The one place the service calls calib and pipeline.
Result<RigCalibrationOutput> CalibrateRigFromSessions(const std::vector<std::filesystem::path>& sessions, int threads, const JobReporter& report);

// Writes rig to dest through a hidden temporary beside it, then links it to its name, so the
// store never holds half a file and an existing file is never replaced.
Status WriteRigIntoStore(const std::filesystem::path& dest, const RigCalibration& rig);

class JobRunner {
 public:
  // calibrate: the work of calibrate jobs; empty runs CalibrateRigFromSessions.
  explicit JobRunner(const JobRunnerOptions& options = {}, CalibrateRigFn calibrate = {});
  // Cancels the jobs still running and waits for them.
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  // Checks the request against the store at once (sessions by name, calibration sessions only,
  // the output name free), then starts the job. One calibrate job runs at a time.
  // wall_ns names the rig when the request gives no output name.
  Result<net::JobStarted> StartCalibration(const net::CalibrateRequest& request, int64_t wall_ns);
  Result<net::JobProgress> Progress(const std::string& job_id) const;
  // Asks the job to stop; returns its progress at that moment.
  Result<net::JobProgress> Cancel(const std::string& job_id);

 private:
  struct Job;
  JobRunnerOptions options_;
  CalibrateRigFn calibrate_;
  std::map<std::string, std::unique_ptr<Job>> jobs_;
  uint64_t counter_ = 0;
};

}  // namespace hair::service
