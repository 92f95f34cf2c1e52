#include "server/service/rig_calibration_job.h"

#include <algorithm>
#include <string>

#include "common/core/clock.h"
#include "server/calib/rig.h"
#include "server/pipeline/calibration_inputs.h"

namespace hair::service {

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

CalibrateRigFn RigCalibrationWork(int threads) {
  threads = std::clamp(threads, 1, 64);
  return [threads](const std::vector<std::filesystem::path>& sessions, const JobReporter& report) {
    return CalibrateRigFromSessions(sessions, threads, report);
  };
}

}  // namespace hair::service
