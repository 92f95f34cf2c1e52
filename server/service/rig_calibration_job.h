// The work of hair-server's calibrate jobs: the rig calibration (server/calib) over the boards
// found in calibration sessions (server/pipeline). In a library of its own, hair::service_calib,
// so that the capture service and its message handlers build and are fuzzed without the
// calibration and the PCL and Ceres under it.
#pragma once

#include <filesystem>
#include <vector>

#include "common/core/status.h"
#include "server/service/job_runner.h"

namespace hair::service {

// The rig from calibration session folders: boards found in the sessions with `threads` threads
// (80 % of the progress), then the rig calibration's steps. A calibration that did not converge
// fails with its report's message; a cancelled run returns a kCancelled status.
Result<RigCalibrationOutput> CalibrateRigFromSessions(const std::vector<std::filesystem::path>& sessions, int threads, const JobReporter& report);

// CalibrateRigFromSessions as a JobRunner's calibrate work; threads 1..64.
CalibrateRigFn RigCalibrationWork(int threads = 2);

}  // namespace hair::service
