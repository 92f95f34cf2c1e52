// hair-session: list the sessions of a store and verify a session against its manifest.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/core/logging.h"
#include "common/io/session_store.h"
#include "server/tools/tool_output.h"

using nlohmann::json;

int main(int argc, char** argv) {
  CLI::App app{"hair-session: inspect and verify capture sessions"};
  app.require_subcommand(1);
  app.fallthrough();  // --json may come before or after the subcommand
  bool as_json = false;
  app.add_flag("--json", as_json, "print one JSON object");
  std::string dir, root;
  auto* verify = app.add_subcommand("verify", "check every file of a session against its manifest's size and sha256");
  verify->add_option("session", dir, "session folder")->required();
  auto* list = app.add_subcommand("list", "list the sessions under a store folder");
  list->add_option("root", root, "session store folder")->required();
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-session", as_json ? "warn" : "info");

  if (*verify) {
    auto r = hair::VerifySession(dir);
    if (!r.ok()) {
      return hair::tools::ReportFailure("hair-session", r.status(), as_json, 2);
    }
    if (as_json) {
      json problems = json::array();
      for (const auto& p : r->problems) problems.push_back({{"path", p.path}, {"problem", p.what}});
      hair::tools::PrintJson({{"ok", r->ok()}, {"session", dir}, {"files_checked", r->files_checked}, {"problems", problems}});
    } else {
      std::cout << dir << ": " << r->BriefReport() << "\n";
    }
    return r->ok() ? 0 : 1;
  }
  json out = json::array();
  for (const auto& p : hair::ListSessions(root)) {
    auto m = hair::ReadManifest(p);
    if (!m.ok()) {
      out.push_back({{"session", p.string()}, {"error", m.status().ToString()}});
      continue;
    }
    out.push_back({{"session", p.string()},
                   {"kind", m->kind},
                   {"label", m->label},
                   {"created_utc", m->created_utc},
                   {"partial", m->partial},
                   {"stations", m->stations.size()},
                   {"files", m->files.size()}});
  }
  if (as_json) {
    hair::tools::PrintJson({{"ok", true}, {"sessions", out}});
  } else {
    for (const auto& s : out)
      std::cout << s["session"].get<std::string>() << "  " << (s.contains("error") ? s["error"].get<std::string>() : s["kind"].get<std::string>())
                << "\n";
  }
  return 0;
}
