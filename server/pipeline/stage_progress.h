// How a batch stage tells its caller how far it is, and hears that it is to stop (issue 14).
// hair-reconstruct draws it as a progress bar or prints it as JSON lines; hair-server's jobs
// stream it to hairctl. A stage calls it between steps; when it returns false the stage stops
// at once, removes what it had half written, and returns a kCancelled status.
#pragma once

#include <functional>
#include <string>

namespace hair::pipeline {

// fraction: how far the stage is, 0..1; step: what it is doing now, for a person ("view 2 of 4").
// Returns false when the stage is to stop.
using StageProgress = std::function<bool(double fraction, const std::string& step)>;

// Reports to progress when there is one; true (go on) when there is none.
inline bool ReportProgress(const StageProgress& progress, double fraction, const std::string& step) { return !progress || progress(fraction, step); }

}  // namespace hair::pipeline
