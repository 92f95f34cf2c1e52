#include "common/core/summary.h"

#include <cstdio>
#include <iterator>

namespace hair {

const char* TerminationName(Termination t) {
  static constexpr const char* kNames[] = {"not run", "converged", "no convergence", "failed"};  // in enum order
  const auto i = static_cast<size_t>(t);
  return i < std::size(kNames) ? kNames[i] : "?";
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
