// A reconstruct job of hair-server (DESIGN §1, issue 14 item 5): hair-reconstruct run as a real
// child process with --json, its progress lines read as they come, cancelled with SIGTERM (then
// SIGKILL), and its end (done, error, cancelled, or a child that died without saying) told apart.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "server/pipeline/reconstruct_events.h"

namespace hair::service {

// One line of hair-reconstruct --json, read with pipeline::ParseReconstructEventLine: a line that
// is not the protocol is an error that quotes it, which the job logs and ignores.
using pipeline::ReconstructEvent;
using pipeline::ReconstructEventKind;

// What a job shows of the run so far: the stage, the fraction of the whole (0..1) and the step.
struct ReconstructProgress {
  std::string stage;
  double fraction = 0;
  std::string message;
};

// The run's progress after event; stage lines move the fraction to the stage's start or end when
// no progress line has said more.
ReconstructProgress ApplyReconstructEvent(ReconstructProgress progress, const ReconstructEvent& event);

struct ReconstructProcessOptions {
  // The hair-reconstruct executable (an absolute path or one relative to the working folder).
  std::filesystem::path executable;
  // Its arguments, after the program name.
  std::vector<std::string> args;
  // Where its stderr goes (created or truncated).
  std::filesystem::path log_path;
  // How long a cancelled child has after SIGTERM before SIGKILL, s (0.1..600).
  double cancel_grace_s = 5;
  Status Validate() const;
};

// How the run ended.
struct ReconstructOutcome {
  enum class End { kDone, kFailed, kCancelled };
  End end = End::kFailed;
  std::string stage;    // the stage it ended in (the error line's, or the last one seen)
  std::string message;  // the error line's message, or what the exit status and the log say
  std::string out;      // kDone: the output folder the done line names
  std::vector<std::string> reused;
  int exit_code = -1;  // the child's exit code, or 128 + signal
  double time_s = 0;   // wall time of the run, s
};

// Runs the child to its end, calling on_event for every line it prints and on_bad_line for every
// line that is not its JSON (both on the calling thread). When cancel becomes true the child gets
// SIGTERM, and SIGKILL (its whole process group) after the grace. An error Status only when the
// child cannot be started.
Result<ReconstructOutcome> RunReconstructProcess(const ReconstructProcessOptions& options, const std::atomic<bool>& cancel,
                                                 const std::function<void(const ReconstructEvent&)>& on_event,
                                                 const std::function<void(const std::string& line, const Status& why)>& on_bad_line);

// The hair-reconstruct a server runs when none is given: the one beside the server's own
// executable (/proc/self/exe), else the first on PATH; empty when there is none.
std::filesystem::path DefaultReconstructExecutable();

}  // namespace hair::service
