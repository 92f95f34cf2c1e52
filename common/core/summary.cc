#include "common/core/summary.h"

#include <cstdio>

namespace hair {

const char* TerminationName(Termination t) {
  switch (t) {
    case Termination::kNotRun: return "not run";
    case Termination::kConverged: return "converged";
    case Termination::kNoConvergence: return "no convergence";
    case Termination::kFailed: return "failed";
  }
  return "?";
}

std::string StageSummary::BriefReport() const {
  char took[48];
  std::snprintf(took, sizeof took, " in %.3g s", time_s);
  std::string s = TerminationName(termination);
  if (termination != Termination::kNotRun) s += took;
  if (termination != Termination::kConverged && !message.empty()) s += ": " + message;
  return s;
}

}  // namespace hair
