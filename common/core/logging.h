// Logging set-up for every tool and daemon (spdlog); libraries below tools do not log.
#pragma once

#include <string>

namespace hair {

// Sets the default spdlog logger: "warn" keeps --json output clean, "info" for daemons.
void SetUpLogging(const std::string& program, const std::string& level = "info");

}  // namespace hair
