// hair-node as a real process that cannot start: it says why, names the file, and exits with 1
// (not a signal), after stopping the camera thread it had already started.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/integration/run_tool.h"

namespace hair::testing {
namespace {

using ::testing::HasSubstr;

TEST(HairNode, AMissingKeyFileIsAClearErrorAndAnExitCodeNotAnAbort) {
  // The simulated camera opens and its thread starts before the keys are read, so this exercises
  // the way out with the camera thread running (it used to end in std::terminate, SIGABRT).
  auto r =
      RunTool("node/hair-node", "--station 1 --camera 'hairsim://station/1?strands=200' --key /nonexistent.key --server-key /nonexistent.pub", true);
  EXPECT_EQ(r.exit_code, 1) << "134 is the shell reporting SIGABRT (128 + 6)\n" << r.out;
  EXPECT_THAT(r.out, HasSubstr("station 1: camera hairsim://station/1")) << "the camera must open for this test to reach the keys";
  EXPECT_THAT(r.out, HasSubstr("cannot open key file /nonexistent.key"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("terminate called")));
}

}  // namespace
}  // namespace hair::testing
