// How the batch tools answer (server/tools): one JSON object on stdout with --json, text for a
// person otherwise, and one shape for a failed command.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/core/status.h"

namespace hair::tools {

// `j` on stdout, indented by `indent` spaces (-1: on one line), then a newline, flushed so that
// a pipe sees each line as it is printed.
void PrintJson(const nlohmann::json& j, int indent = 2);

// With as_json `j` (indented by 2), else `text`, on stdout, then a newline.
void PrintResult(bool as_json, const nlohmann::json& j, const std::string& text);

// A command that failed: {"ok": false, "error": "<status>"} on stdout with as_json, else
// "<tool>: <status>" on stderr. Returns exit_code, for `return ReportFailure(...)` from main.
int ReportFailure(const std::string& tool, const Status& status, bool as_json, int exit_code = 1);
// The same for a message that is already written for a person (no status code before it).
int ReportFailure(const std::string& tool, const std::string& message, bool as_json, int exit_code = 1);

}  // namespace hair::tools
