#include "common/core/summary.h"

#include <gtest/gtest.h>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"

namespace hair {
namespace {

TEST(StageSummary, StartsAsNotRunAndSaysSo) {
  StageSummary s;
  EXPECT_EQ(s.termination, Termination::kNotRun);
  EXPECT_FALSE(s.converged());
  EXPECT_EQ(s.BriefReport(), "not run: the stage was not called");
}

TEST(StageSummary, BriefReportGivesTheEndTheTimeAndWhyItDidNotConverge) {
  StageSummary s;
  s.termination = Termination::kConverged;
  s.message = "fine";
  s.time_s = 0.25;
  EXPECT_TRUE(s.converged());
  EXPECT_EQ(s.BriefReport(), "converged in 0.25 s");
  s.termination = Termination::kNoConvergence;
  s.message = "reached 60 iterations";
  EXPECT_EQ(s.BriefReport(), "no convergence in 0.25 s: reached 60 iterations");
  s.termination = Termination::kFailed;
  EXPECT_EQ(std::string(TerminationName(s.termination)), "failed");
}

TEST(Stopwatch, MeasuresMonotonicSecondsAndRestarts) {
  Stopwatch w;
  const int64_t until = MonotonicNs() + 2'000'000;
  while (MonotonicNs() < until) {
  }
  const double a = w.ElapsedS();
  EXPECT_GE(a, 2e-3);
  EXPECT_LT(a, 1.0);
  w.Restart();
  EXPECT_LT(w.ElapsedS(), a);
}

}  // namespace
}  // namespace hair
