// hair-server: registers the stations, syncs their clocks, runs synchronised captures and writes
// every capture to the session store; runs calibrate and reconstruct jobs one at a time; with
// --http serves the operator web console (server/web).
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <csignal>
#include <sstream>

#include "common/core/logging.h"
#include "server/service/capture_server.h"
#include "server/service/rig_calibration_job.h"
#include "server/web/web_console.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-server: the capture server of a hair-rig"};
  hair::service::CaptureServerOptions o;
  std::string root = "sessions", log_level = "info";
  app.add_option("--stations", o.station_endpoint, "endpoint the stations connect to");
  app.add_option("--operators", o.operator_endpoint, "endpoint hairctl connects to");
  app.add_option("--sessions", root, "session store folder");
  std::string calibrations;
  app.add_option("--calibrations", calibrations, "calibration store folder (default: 'calibrations' beside the session store)");
  std::string reconstructions, reconstruct_args;
  app.add_option("--reconstructions", reconstructions,
                 "where reconstruct jobs write <session>/ (default: 'reconstructions' beside the session store)");
  app.add_option("--reconstruct-exe", o.reconstruct_executable,
                 "the hair-reconstruct reconstruct jobs run (default: beside hair-server, else on PATH)");
  app.add_option("--reconstruct-args", reconstruct_args,
                 "extra arguments for every hair-reconstruct, one string (e.g. \"--quality preview --no-render\")");
  app.add_option("--cancel-grace-s", o.cancel_grace_s, "how long a cancelled reconstruct has between SIGTERM and SIGKILL")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--expect", o.expected_stations, "stations a full capture must have (default: every station that registered since the server started)");
  app.add_option("--heartbeat-timeout-ms", o.heartbeat_timeout_ms, "silence after which a station is lost");
  app.add_option("--capture-timeout-ms", o.capture_timeout_ms, "how long a capture waits for each station");
  app.add_option("--trigger-margin-ms", o.trigger_margin_ms, "trigger time T = now + this");
  std::string keys;
  app.add_option("--keys", keys, "CURVE keys folder: server.key, authorized_keys/stations/*.pub, authorized_keys/operators/*.pub");
  app.add_flag("--insecure", o.insecure, "plaintext sockets, any peer accepted (closed test bench only)");
  std::string http, token_file, web_root, annotations;
  app.add_option("--http", http, "serve the web console on HOST:PORT (e.g. 127.0.0.1:8470; localhost unless a host is given)");
  app.add_option("--http-token-file", token_file, "the console's operator token (default: KEYS/console.token)");
  app.add_option("--web-root", web_root, "the console's files (default: share/hair-rig/web beside hair-server, else the source tree's)");
  app.add_option("--annotations", annotations,
                 "annotation store: the console saves <session>.json here (default: 'annotations' beside the session store)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-server", log_level);
  o.session_root = root;
  o.calibration_root = calibrations.empty() ? std::filesystem::absolute(root).parent_path() / "calibrations" : std::filesystem::path(calibrations);
  o.reconstruction_root =
      reconstructions.empty() ? std::filesystem::absolute(root).parent_path() / "reconstructions" : std::filesystem::path(reconstructions);
  std::istringstream words(reconstruct_args);
  for (std::string w; words >> w;) o.reconstruct_args.push_back(w);
  o.annotation_root = annotations.empty() ? std::filesystem::absolute(root).parent_path() / "annotations" : std::filesystem::path(annotations);
  o.keys_dir = keys;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  hair::service::CaptureServer server(o, hair::service::RigCalibrationWork());
  if (hair::Status s = server.Bind(); !s.ok()) {
    spdlog::error("{}", s.ToString());
    return 1;
  }
  spdlog::info("stations on {}, operators on {}, sessions in {}", server.bound_station_endpoint(), server.bound_operator_endpoint(), root);
  std::unique_ptr<hair::web::WebConsole> console;
  if (!http.empty()) {
    hair::web::WebConsoleOptions w;
    w.listen = http.find(':') == std::string::npos ? "127.0.0.1:" + http : http;
    if (token_file.empty() && !keys.empty()) token_file = (std::filesystem::path(keys) / "console.token").string();
    if (token_file.empty()) {
      spdlog::error("--http needs the console's token: give --http-token-file FILE or --keys KEYS (KEYS/console.token; hair-keys rig writes it)");
      return 1;
    }
    auto token = hair::web::ReadConsoleToken(token_file);
    if (!token.ok()) {
      spdlog::error("console token: {}", token.status().ToString());
      return 1;
    }
    w.token = *token;
    w.static_root = web_root.empty() ? hair::web::DefaultConsoleRoot() : std::filesystem::path(web_root);
    w.session_root = o.session_root;
    w.annotation_root = o.annotation_root;
    w.reconstruction_root = o.reconstruction_root;
    hair::service::OperatorClientOptions co;
    co.timeout_ms = 5000;
    co.capture_extra_ms = o.capture_timeout_ms + o.trigger_margin_ms + 10000;
    hair::service::OperatorClient in_process(
        co, [&server](hair::net::Payload request, int timeout_ms) { return server.AskLocal(std::move(request), timeout_ms); });
    console = std::make_unique<hair::web::WebConsole>(w, in_process, &server.previews());
    if (hair::Status s = console->Start(); !s.ok()) {
      spdlog::error("web console: {}", s.ToString());
      return 1;
    }
    const std::string host = w.listen.substr(0, w.listen.rfind(':'));
    spdlog::info("web console on http://{}:{}/ (files from {})", host, console->port(), w.static_root.string());
  }
  server.Run(g_stop);
  if (console) console->Stop();
  return 0;
}
