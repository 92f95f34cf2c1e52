// The core every stage's summary shares (DESIGN §2, STYLE: a stage is Options -> function ->
// Result): how the stage ended, why, and how long it took.
#pragma once

#include <string>

namespace hair {

// How a stage ended. Non-convergence is data, not an error: the caller reads it and decides.
enum class Termination {
  kNotRun,         // the stage was not called, or stopped before it started
  kConverged,      // it ran to the end (an iterative stage met its tolerances)
  kNoConvergence,  // it ran out of iterations, or its result missed the quality it must reach
  kFailed,         // it could not produce a result from these inputs (too few pairs, views, ...)
};
const char* TerminationName(Termination t);

struct StageSummary {
  Termination termination = Termination::kNotRun;
  // Why it ended as it did, for a person; the stage that was not called says so.
  std::string message = "the stage was not called";
  // Wall time the stage took, seconds (monotonic clock).
  double time_s = 0;

  bool converged() const { return termination == Termination::kConverged; }
  // "converged in 0.12 s", or "no convergence in 3.4 s: <message>".
  std::string BriefReport() const;
};

}  // namespace hair
