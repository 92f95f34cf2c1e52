#include "server/tools/tool_output.h"

#include <iostream>

namespace hair::tools {

void PrintJson(const nlohmann::json& j, int indent) { std::cout << j.dump(indent) << std::endl; }

void PrintResult(bool as_json, const nlohmann::json& j, const std::string& text) {
  if (as_json)
    PrintJson(j);
  else
    std::cout << text << "\n";
}

int ReportFailure(const std::string& tool, const Status& status, bool as_json, int exit_code) {
  return ReportFailure(tool, status.ToString(), as_json, exit_code);
}

int ReportFailure(const std::string& tool, const std::string& message, bool as_json, int exit_code) {
  if (as_json)
    PrintJson({{"ok", false}, {"error", message}}, -1);
  else
    std::cerr << tool << ": " << message << "\n";
  return exit_code;
}

}  // namespace hair::tools
