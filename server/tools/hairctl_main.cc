// hairctl: the remote operator's command line for a hair-server. The client and its reply
// handling live in server/service/operator_client.h; this file parses flags and prints.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/core/clock.h"
#include "server/service/operator_client.h"
#include "server/service/operator_json.h"
#include "server/tools/tool_output.h"

using nlohmann::json;
namespace net = hair::net;
namespace service = hair::service;

namespace {

bool g_json = false;
std::atomic<bool> g_stop{false};

int Fail(const std::string& why, int code = 2) { return hair::tools::ReportFailure("hairctl", why, g_json, code); }
int Fail(const hair::Status& status) { return Fail(status.message()); }

std::string UtcNow() { return hair::UtcIso8601(hair::WallClockNs()); }

// One line per change, flushed at once so that a log or a pipe sees it as it happens.
void PrintEvent(const service::WatchEvent& e) {
  if (g_json) {
    json fields = e.fields;
    fields["time"] = UtcNow();
    fields["event"] = e.name;
    hair::tools::PrintJson(fields, -1);
  } else {
    std::cout << UtcNow() << "  " << e.fields.value("text", e.name) << std::endl;
  }
}

void PrintJobs(const net::ListJobsReply& r) {
  const json js = service::JobsJson(r);
  if (g_json) {
    hair::tools::PrintJson({{"ok", true}, {"jobs", js}});
    return;
  }
  for (const auto& p : r.jobs)
    std::printf("%-16s %-10s %4.0f%%  %-22s %s\n", p.job_id.c_str(), net::JobStateName(p.state), 100 * p.fraction, p.stage.c_str(),
                p.result_path.c_str());
}

// hairctl watch: polls the server and prints what changed, until interrupted or for_s has passed.
int Watch(const service::OperatorClient& client, int interval_ms, double for_s) {
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  service::RigWatch watch(client.options().endpoint);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(for_s);
  while (!g_stop && (for_s <= 0 || std::chrono::steady_clock::now() < until)) {
    auto look = service::LookAtRig(client);
    if (g_stop) break;  // interrupted while asking: no answer is not news
    for (const auto& e : watch.Update(look)) PrintEvent(e);
    for (int waited = 0; waited < interval_ms && !g_stop; waited += 50) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

void PrintProgress(const net::JobProgress& p, bool last) {
  const bool running = p.state == net::JobState::kRunning && !p.message.empty();
  if (g_json && last)
    hair::tools::PrintJson({{"ok", p.state != net::JobState::kFailed},
                            {"job_id", p.job_id},
                            {"state", net::JobStateName(p.state)},
                            {"stage", p.stage},
                            {"fraction", p.fraction},
                            {"message", p.message},
                            {"result", p.result_path}});
  else if (g_json)
    hair::tools::PrintJson({{"event", "progress"},
                            {"job_id", p.job_id},
                            {"state", net::JobStateName(p.state)},
                            {"stage", p.stage},
                            {"fraction", p.fraction},
                            {"message", p.message}},
                           -1);
  else
    std::printf("%3.0f%%  %-10s %s%s\n", 100 * p.fraction, net::JobStateName(p.state), p.stage.c_str(), running ? (": " + p.message).c_str() : "");
  std::fflush(stdout);
}

// calibrate and reconstruct (start a job and follow it), job (one look, or following with
// --follow) and cancel. Following prints a line per stage change; the exit code is 0 only for a
// job that succeeded.
int Job(const service::OperatorClient& client, const std::function<hair::Result<net::JobStarted>()>& start, std::string id, bool cancel, bool no_wait,
        bool follow) {
  if (start) {
    auto started = start();
    if (!started.ok()) return Fail(started.status());
    id = started->job_id;
    if (!g_json) std::printf("job %s started\n", id.c_str());
    if (no_wait) {
      if (g_json) hair::tools::PrintJson({{"ok", true}, {"job_id", id}}, -1);
      return 0;
    }
    follow = true;
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  service::JobProgressLines lines(follow);
  auto last = service::FollowJob(
      client, id, cancel, follow,
      [&](const net::JobProgress& p) {
        if (lines.Shows(p)) PrintProgress(p, net::IsFinished(p.state) || !follow || g_stop);
      },
      300, [] { return g_stop.load(); });
  if (!last.ok()) return Fail(last.status());
  if (!g_json && !last->message.empty() && last->state != net::JobState::kRunning)
    std::printf("%s%s", last->message.c_str(), last->message.ends_with('\n') ? "" : "\n");
  if (!g_json && last->state == net::JobState::kSucceeded) std::printf("wrote %s\n", last->result_path.c_str());
  return last->state == net::JobState::kFailed || last->state == net::JobState::kCancelled ? 1 : 0;
}

void PrintStations(const net::ListStationsReply& r) {
  const json st = service::StationsJson(r);
  if (g_json) {
    hair::tools::PrintJson({{"ok", true}, {"stations", st}});
    return;
  }
  std::printf("%-8s %-18s %-10s %6s %14s %12s  %s\n", "station", "host", "state", "fps", "clock off ms", "last beat", "devices");
  for (const auto& s : st) {
    std::string devs;
    for (const auto& d : s["devices"]) devs += (devs.empty() ? "" : ", ") + d.get<std::string>();
    std::printf("%-8d %-18s %-10s %6.1f %14.3f %9.0f ms  %s\n", s["station"].get<int>(), s["host"].get<std::string>().c_str(),
                s["state"].get<std::string>().c_str(), s["fps"].get<double>(), s["clock_offset_ms"].get<double>(),
                s["last_heartbeat_ago_ms"].get<double>(), devs.c_str());
  }
}

void PrintCapture(const net::CaptureReply& c) {
  if (g_json) {
    json j = service::CaptureJson(c);
    j["ok"] = true;
    hair::tools::PrintJson(j);
    return;
  }
  std::printf("session %s%s\n", c.session_path.c_str(), c.partial ? "  (PARTIAL)" : "");
  std::printf("%.1f MB on the wire; on disk %.2f s after the trigger\n", c.wire_bytes / 1e6, c.trigger_to_disk_s);
  std::printf("%-8s %-8s %12s  %s\n", "station", "present", "max skew ms", "note");
  for (const auto& s : c.skews) std::printf("%-8d %-8s %12.2f  %s\n", s.station_id, s.present ? "yes" : "NO", s.max_skew_ms, s.error.c_str());
}

void PrintSessions(const net::ListSessionsReply& r) {
  const json ss = service::SessionsJson(r);
  if (g_json)
    hair::tools::PrintJson({{"ok", true}, {"sessions", ss}});
  else
    for (const auto& s : ss) std::printf("%s%s\n", s["path"].get<std::string>().c_str(), s["partial"].get<bool>() ? "  (partial)" : "");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hairctl: operate a hair-rig capture server"};
  app.require_subcommand(1);
  app.fallthrough();
  service::OperatorClientOptions o;
  std::string label;
  int frames = 8;
  bool calibration = false, no_dslr = false;
  app.add_option("--server", o.endpoint, "the server's operator endpoint");
  app.add_option("--timeout-ms", o.timeout_ms, "how long to wait for the server (capture waits longer)");
  app.add_flag("--json", g_json, "print one JSON object");
  if (const char* k = std::getenv("HAIR_KEY")) o.key_file = k;
  if (const char* k = std::getenv("HAIR_SERVER_KEY")) o.server_key_file = k;
  app.add_option("--key", o.key_file, "this operator's CURVE key pair (.key); default $HAIR_KEY");
  app.add_option("--server-key", o.server_key_file, "the server's public key (.pub); default $HAIR_SERVER_KEY");
  app.add_flag("--insecure", o.insecure, "plaintext, for a closed test bench");
  auto* status = app.add_subcommand("status", "table of stations: id, host, devices, fps, clock offset, last heartbeat");
  auto* capture = app.add_subcommand("capture", "trigger a synchronised capture on every station");
  capture->add_option("--label", label, "session label ([A-Za-z0-9._-])")->required();
  capture->add_option("--frames", frames, "depth frames averaged per station")->check(CLI::Range(1, 64));
  capture->add_flag("--calibration", calibration, "a calibration capture (board in view)");
  capture->add_flag("--no-dslr", no_dslr, "skip the DSLR stills");
  auto* sessions = app.add_subcommand("sessions", "list the sessions in the server's store");
  auto* watch = app.add_subcommand("watch", "print station, session and job changes as they happen, until Ctrl-C");
  int interval_ms = 1000;
  double for_s = 0;
  watch->add_option("--interval-ms", interval_ms, "how often to ask the server")->check(CLI::Range(100, 60000));
  watch->add_option("--for-s", for_s, "stop after this many seconds (0: until interrupted)")->check(CLI::Range(0.0, 1e7));
  auto* calibrate = app.add_subcommand("calibrate", "calibrate the rig from stored calibration sessions, as a server job; prints its progress");
  std::vector<std::string> calib_sessions;
  std::string calib_name, job_id;
  bool no_wait = false;
  calibrate->add_option("sessions", calib_sessions, "calibration sessions by name (hairctl sessions lists them)")->required()->expected(1, -1);
  calibrate->add_option("--name", calib_name, "name of the rig file in the server's calibration store (default rig-<UTC>)");
  calibrate->add_flag("--no-wait", no_wait, "print the job id and return");
  auto* reconstruct =
      app.add_subcommand("reconstruct", "reconstruct a stored hair session with hair-reconstruct, as a server job; prints its progress");
  std::string recon_session, recon_rig;
  reconstruct->add_option("session", recon_session, "the hair session by name (hairctl sessions lists them)")->required();
  reconstruct->add_option("--calibration", recon_rig, "the rig's name in the server's calibration store (default: the newest there)");
  reconstruct->add_flag("--no-wait", no_wait, "print the job id and return");
  bool with_annotations = false;
  reconstruct->add_flag("--annotations", with_annotations,
                        "use the operator's strand annotations of the session (saved in the web console's annotation tool)");
  auto* job = app.add_subcommand("job", "a job's state and progress");
  job->add_option("id", job_id, "job id")->required();
  bool follow = false;
  job->add_flag("--follow", follow, "print its progress until it ends");
  auto* jobs = app.add_subcommand("jobs", "every job of the server: queued, running and finished");
  auto* cancel = app.add_subcommand("cancel", "cancel a running job");
  cancel->add_option("id", job_id, "job id")->required();
  CLI11_PARSE(app, argc, argv);
  if (hair::Status s = o.Validate(); !s.ok()) return Fail(s);
  const service::OperatorClient client(o);

  if (*watch) return Watch(client, interval_ms, for_s);
  if (*calibrate)
    return Job(
        client,
        [&] {
          return client.Calibrate({calib_sessions, calib_name});
        },
        "", false, no_wait, true);
  if (*reconstruct)
    return Job(
        client,
        [&] {
          return client.Reconstruct({recon_session, recon_rig, with_annotations});
        },
        "", false, no_wait, true);
  if (*job || *cancel) return Job(client, {}, job_id, bool(*cancel), false, follow);
  if (*jobs) {
    auto r = client.ListJobs();
    if (!r.ok()) return Fail(r.status());
    PrintJobs(*r);
    return 0;
  }
  if (*status) {
    auto r = client.ListStations();
    if (!r.ok()) return Fail(r.status());
    PrintStations(*r);
  } else if (*capture) {
    net::CaptureRequest req{label, calibration ? net::CaptureKind::kCalibration : net::CaptureKind::kHair, uint32_t(frames), !no_dslr};
    auto r = client.Capture(req);
    if (!r.ok()) return Fail(r.status());
    PrintCapture(*r);
  } else if (*sessions) {
    auto r = client.ListSessions();
    if (!r.ok()) return Fail(r.status());
    PrintSessions(*r);
  }
  return 0;
}
