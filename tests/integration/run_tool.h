// Runs a built tool as a real process and captures its exit code and standard output.
#pragma once

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

#include "tests/support/test_data.h"

namespace hair::testing {

struct ToolRun {
  int exit_code = -1;
  std::string out;
};

// With stderr, the tool's log lines and errors are captured too.
inline ToolRun RunTool(const std::string& tool, const std::string& args, bool with_stderr = false) {
  std::string cmd = BuiltTool(tool).string() + " " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
  ToolRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace hair::testing
