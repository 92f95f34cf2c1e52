// hairctl: the remote operator's command line for a hair-server.
#include <CLI/CLI.hpp>
#include <chrono>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <map>
#include <set>
#include <thread>
#include <variant>
#include <iostream>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/net/curve.h"
#include "common/net/wire.h"

using nlohmann::json;

namespace {

bool g_json = false;

int Fail(const std::string& why, int code = 2) {
  if (g_json) std::cout << json{{"ok", false}, {"error", why}}.dump() << "\n";
  else std::cerr << "hairctl: " << why << "\n";
  return code;
}

// One request, one reply within timeout_ms, or an error that says what to check.
struct Security {
  std::string key_file, server_key_file;
  bool insecure = false;
};

std::variant<hair::v1::Envelope, std::string> Ask(const std::string& endpoint, const Security& sec, hair::v1::Envelope request, int timeout_ms) {
  zmq::context_t ctx(1);
  zmq::socket_t sock(ctx, zmq::socket_type::dealer);
  sock.set(zmq::sockopt::linger, 0);
  if (!sec.insecure) {
    if (sec.key_file.empty() || sec.server_key_file.empty())
      return std::string("no keys: give --key OPERATOR.key and --server-key SERVER.pub (or set HAIR_KEY and HAIR_SERVER_KEY), or --insecure");
    auto mine = hair::net::ReadCurveKeyFile(sec.key_file);
    if (!mine.ok()) return mine.status().ToString();
    auto server = hair::net::ReadCurveKeyFile(sec.server_key_file);
    if (!server.ok()) return server.status().ToString();
    hair::net::MakeCurveClient(sock, *mine, server->public_z85);
  }
  try {
    sock.connect(endpoint);
  } catch (const zmq::error_t& e) {
    return std::string("cannot connect to ") + endpoint + ": " + e.what();
  }
  request.set_message_id(1);
  if (hair::Status s = hair::net::Send(sock, "", request); !s.ok()) return s.ToString();
  zmq::pollitem_t items[] = {{sock.handle(), 0, ZMQ_POLLIN, 0}};
  hair::net::PollOrInterrupted(items, 1, std::chrono::milliseconds(timeout_ms));
  if (!(items[0].revents & ZMQ_POLLIN))
    return "no reply from " + endpoint + " within " + std::to_string(timeout_ms / 1000.0).substr(0, 4) +
           " s; is hair-server running there, and is this operator's key in its authorized_keys/operators?";
  auto r = hair::net::Receive(sock, false, {});
  if (auto* err = std::get_if<hair::net::WireError>(&r)) return "bad reply from the server: " + err->status.ToString();
  hair::v1::Envelope e = std::get<hair::net::WireMessage>(r).envelope;
  if (e.has_error()) return "the server says: " + e.error().message();
  if (e.has_reject()) return "the server refused: " + e.reject().message();
  return e;
}

const char* StateName(hair::v1::StationState s) {
  switch (s) {
    case hair::v1::STATION_STATE_STREAMING: return "streaming";
    case hair::v1::STATION_STATE_CAPTURING: return "capturing";
    case hair::v1::STATION_STATE_ERROR: return "error";
    case hair::v1::STATION_STATE_LOST: return "LOST";
    case hair::v1::STATION_STATE_STARTING: return "starting";
    default: return "registered";
  }
}

std::atomic<bool> g_stop{false};

std::string UtcNow() {
  auto now = std::chrono::system_clock::now();
  std::time_t t = std::chrono::system_clock::to_time_t(now);
  int ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::gmtime(&t));
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, ms);
  return out;
}

// One line per change, flushed at once so that a log or a pipe sees it as it happens.
void Event(const std::string& what, json fields) {
  if (g_json) {
    fields["time"] = UtcNow();
    fields["event"] = what;
    std::cout << fields.dump() << std::endl;
  } else {
    std::cout << UtcNow() << "  " << fields.value("text", what) << std::endl;
  }
}

// hairctl watch: polls the server and prints what changed: stations joining, changing state,
// going lost or silent, new sessions, and the server itself going away and coming back.
int Watch(const std::string& server, const Security& sec, int interval_ms, double for_s, int timeout_ms) {
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  std::map<uint32_t, std::string> state;
  std::set<std::string> sessions;
  bool first = true, reachable = true;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(for_s);
  while (!g_stop && (for_s <= 0 || std::chrono::steady_clock::now() < until)) {
    hair::v1::Envelope a, b;
    a.mutable_list_stations();
    b.mutable_list_sessions();
    auto st = Ask(server, sec, a, timeout_ms);
    auto ss = std::holds_alternative<hair::v1::Envelope>(st) ? Ask(server, sec, b, timeout_ms) : st;
    if (g_stop) break;  // interrupted while asking: no answer is not news
    if (auto* why = std::get_if<std::string>(&ss)) {
      if (reachable) Event("server_unreachable", {{"text", "server unreachable: " + *why}, {"error", *why}});
      reachable = false;
    } else {
      if (!reachable) Event("server_back", {{"text", "server answers again at " + server}});
      reachable = true;
      std::set<uint32_t> seen;
      for (const auto& s : std::get<hair::v1::Envelope>(st).stations().stations()) {
        seen.insert(s.station_id());
        std::string now = StateName(s.state());
        auto it = state.find(s.station_id());
        char text[200];
        if (it == state.end()) {
          std::snprintf(text, sizeof text, "station %u %s on %s (clock offset %.3f ms)", s.station_id(), now.c_str(), s.host().c_str(),
                        s.clock_offset_ms());
          Event("station", {{"text", text}, {"station", s.station_id()}, {"state", now}, {"host", s.host()}});
        } else if (it->second != now) {
          std::snprintf(text, sizeof text, "station %u %s -> %s (last heartbeat %.0f ms ago)", s.station_id(), it->second.c_str(), now.c_str(),
                        s.last_heartbeat_age_ms());
          Event("station", {{"text", text}, {"station", s.station_id()}, {"state", now}, {"was", it->second}});
        }
        state[s.station_id()] = now;
      }
      for (auto it = state.begin(); it != state.end();) {
        if (seen.count(it->first)) { ++it; continue; }
        Event("station", {{"text", "station " + std::to_string(it->first) + " left the registry"}, {"station", it->first}, {"state", "gone"}});
        it = state.erase(it);
      }
      for (const auto& s : std::get<hair::v1::Envelope>(ss).sessions().sessions()) {
        if (!sessions.insert(s.path()).second || first) continue;
        std::string kind = s.kind() == hair::v1::CAPTURE_KIND_CALIBRATION ? "calibration" : "hair";
        Event("session", {{"text", "new " + kind + " session " + s.path() + (s.partial() ? " (PARTIAL)" : "")}, {"session", s.path()},
                          {"kind", kind}, {"partial", s.partial()}});
      }
      if (first) Event("watching", {{"text", "watching " + server + ": " + std::to_string(state.size()) + " stations, " +
                                             std::to_string(sessions.size()) + " sessions"},
                                    {"stations", state.size()}, {"sessions", sessions.size()}});
      first = false;
    }
    for (int waited = 0; waited < interval_ms && !g_stop; waited += 50) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

}  // namespace

const char* JobStateName(hair::v1::JobState s) {
  switch (s) {
    case hair::v1::JOB_STATE_QUEUED: return "queued";
    case hair::v1::JOB_STATE_RUNNING: return "running";
    case hair::v1::JOB_STATE_SUCCEEDED: return "succeeded";
    case hair::v1::JOB_STATE_FAILED: return "failed";
    case hair::v1::JOB_STATE_CANCELLED: return "cancelled";
    default: return "unknown";
  }
}

// calibrate (start a job and follow it), job (one look) and cancel. Following prints a line per
// stage change; the exit code is 0 only for a job that succeeded.
int Job(const std::string& server, const Security& sec, int timeout_ms, const std::vector<std::string>& sessions, const std::string& name, std::string id,
        bool cancel, bool no_wait) {
  if (!sessions.empty()) {
    hair::v1::Envelope req;
    for (const auto& s : sessions) req.mutable_calibrate()->add_sessions(s);
    req.mutable_calibrate()->set_output_name(name);
    auto reply = Ask(server, sec, req, timeout_ms);
    if (auto* why = std::get_if<std::string>(&reply)) return Fail(*why);
    id = std::get<hair::v1::Envelope>(reply).job_started().job_id();
    if (!g_json) std::printf("job %s started\n", id.c_str());
    if (no_wait) {
      if (g_json) std::cout << json{{"ok", true}, {"job_id", id}}.dump() << "\n";
      return 0;
    }
  }
  std::string last_stage;
  double last_fraction = -1;
  for (;;) {
    hair::v1::Envelope req;
    if (cancel) req.mutable_cancel_job()->set_job_id(id);
    else req.mutable_job_status()->set_job_id(id);
    auto reply = Ask(server, sec, req, timeout_ms);
    if (auto* why = std::get_if<std::string>(&reply)) return Fail(*why);
    const auto& p = std::get<hair::v1::Envelope>(reply).job_progress();
    const bool done = p.state() == hair::v1::JOB_STATE_SUCCEEDED || p.state() == hair::v1::JOB_STATE_FAILED || p.state() == hair::v1::JOB_STATE_CANCELLED;
    const bool follow = !sessions.empty();
    if (p.stage() != last_stage || done || !follow) {
      // Image counts change fast: a line per stage, not per image.
      const std::string stage_kind = p.stage().substr(0, p.stage().find(" ("));
      if (stage_kind != last_stage.substr(0, last_stage.find(" (")) || p.fraction() >= last_fraction + 0.1 || done || !follow) {
        last_fraction = p.fraction();
        if (g_json && (done || !follow))
          std::cout << json{{"ok", p.state() != hair::v1::JOB_STATE_FAILED}, {"job_id", p.job_id()}, {"state", JobStateName(p.state())}, {"stage", p.stage()},
                            {"fraction", p.fraction()}, {"message", p.message()}, {"result", p.result_path()}}
                           .dump(2)
                    << "\n";
        else if (g_json)
          std::cout << json{{"event", "progress"}, {"job_id", p.job_id()}, {"stage", p.stage()}, {"fraction", p.fraction()}}.dump() << "\n";
        else
          std::printf("%3.0f%%  %-10s %s\n", 100 * p.fraction(), JobStateName(p.state()), p.stage().c_str());
        std::fflush(stdout);
      }
      last_stage = p.stage();
    }
    if (done || !follow) {
      if (!g_json && !p.message().empty()) std::printf("%s", p.message().c_str());
      if (!g_json && p.state() == hair::v1::JOB_STATE_SUCCEEDED) std::printf("wrote %s\n", p.result_path().c_str());
      return p.state() == hair::v1::JOB_STATE_FAILED || p.state() == hair::v1::JOB_STATE_CANCELLED ? 1 : 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
}

int main(int argc, char** argv) {
  CLI::App app{"hairctl: operate a hair-rig capture server"};
  app.require_subcommand(1);
  app.fallthrough();
  std::string server = "tcp://127.0.0.1:5771", label;
  int timeout_ms = 3000, frames = 8;
  bool calibration = false, no_dslr = false;
  app.add_option("--server", server, "the server's operator endpoint");
  app.add_option("--timeout-ms", timeout_ms, "how long to wait for the server (capture waits longer)");
  app.add_flag("--json", g_json, "print one JSON object");
  Security sec;
  if (const char* k = std::getenv("HAIR_KEY")) sec.key_file = k;
  if (const char* k = std::getenv("HAIR_SERVER_KEY")) sec.server_key_file = k;
  app.add_option("--key", sec.key_file, "this operator's CURVE key pair (.key); default $HAIR_KEY");
  app.add_option("--server-key", sec.server_key_file, "the server's public key (.pub); default $HAIR_SERVER_KEY");
  app.add_flag("--insecure", sec.insecure, "plaintext, for a closed test bench");
  auto* status = app.add_subcommand("status", "table of stations: id, host, devices, fps, clock offset, last heartbeat");
  auto* capture = app.add_subcommand("capture", "trigger a synchronised capture on every station");
  capture->add_option("--label", label, "session label ([A-Za-z0-9._-])")->required();
  capture->add_option("--frames", frames, "depth frames averaged per station")->check(CLI::Range(1, 64));
  capture->add_flag("--calibration", calibration, "a calibration capture (board in view)");
  capture->add_flag("--no-dslr", no_dslr, "skip the DSLR stills");
  auto* sessions = app.add_subcommand("sessions", "list the sessions in the server's store");
  auto* watch = app.add_subcommand("watch", "print station and session changes as they happen, until Ctrl-C");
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
  auto* job = app.add_subcommand("job", "a job's state and progress");
  job->add_option("id", job_id, "job id")->required();
  auto* cancel = app.add_subcommand("cancel", "cancel a running job");
  cancel->add_option("id", job_id, "job id")->required();
  CLI11_PARSE(app, argc, argv);
  if (*watch) return Watch(server, sec, interval_ms, for_s, timeout_ms);
  if (*calibrate || *job || *cancel) return Job(server, sec, timeout_ms, *calibrate ? calib_sessions : std::vector<std::string>{}, calib_name, job_id, bool(*cancel), no_wait);

  hair::v1::Envelope req;
  int wait = timeout_ms;
  if (*status) req.mutable_list_stations();
  if (*sessions) req.mutable_list_sessions();
  if (*capture) {
    auto* c = req.mutable_capture();
    c->set_label(label);
    c->set_depth_frames(uint32_t(frames));
    c->set_kind(calibration ? hair::v1::CAPTURE_KIND_CALIBRATION : hair::v1::CAPTURE_KIND_HAIR);
    c->set_dslr(!no_dslr);
    wait = timeout_ms + 60000;  // the server answers when every station has answered or timed out
  }
  auto reply = Ask(server, sec, req, wait);
  if (auto* why = std::get_if<std::string>(&reply)) return Fail(*why);
  const hair::v1::Envelope& e = std::get<hair::v1::Envelope>(reply);

  if (*status) {
    json st = json::array();
    for (const auto& s : e.stations().stations()) {
      json devs = json::array();
      for (const auto& d : s.devices()) devs.push_back(d.model());
      st.push_back({{"station", s.station_id()}, {"host", s.host()}, {"state", StateName(s.state())}, {"devices", devs}, {"fps", s.fps()},
                    {"clock_offset_ms", s.clock_offset_ms()}, {"clock_drift_ppm", s.clock_drift_ppm()},
                    {"last_heartbeat_ago_ms", s.last_heartbeat_age_ms()}, {"frames_dropped", s.frames_dropped()}});
    }
    if (g_json) {
      std::cout << json{{"ok", true}, {"stations", st}}.dump(2) << "\n";
    } else {
      std::printf("%-8s %-18s %-10s %6s %14s %12s  %s\n", "station", "host", "state", "fps", "clock off ms", "last beat", "devices");
      for (const auto& s : st) {
        std::string devs;
        for (const auto& d : s["devices"]) devs += (devs.empty() ? "" : ", ") + d.get<std::string>();
        std::printf("%-8d %-18s %-10s %6.1f %14.3f %9.0f ms  %s\n", s["station"].get<int>(), s["host"].get<std::string>().c_str(),
                    s["state"].get<std::string>().c_str(), s["fps"].get<double>(), s["clock_offset_ms"].get<double>(),
                    s["last_heartbeat_ago_ms"].get<double>(), devs.c_str());
      }
    }
  } else if (*capture) {
    const auto& c = e.capture_reply();
    json sk = json::array();
    for (const auto& s : c.skews()) sk.push_back({{"station", s.station_id()}, {"present", s.present()}, {"max_skew_ms", s.max_skew_ms()}, {"error", s.error()}});
    if (g_json) {
      std::cout << json{{"ok", true},          {"capture_id", c.capture_id()}, {"session", c.session_path()},
                        {"partial", c.partial()}, {"skews", sk},                {"wire_bytes", c.wire_bytes()},
                        {"trigger_to_disk_s", c.trigger_to_disk_s()}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("session %s%s\n", c.session_path().c_str(), c.partial() ? "  (PARTIAL)" : "");
      std::printf("%.1f MB on the wire; on disk %.2f s after the trigger\n", c.wire_bytes() / 1e6, c.trigger_to_disk_s());
      std::printf("%-8s %-8s %12s  %s\n", "station", "present", "max skew ms", "note");
      for (const auto& s : c.skews())
        std::printf("%-8u %-8s %12.2f  %s\n", s.station_id(), s.present() ? "yes" : "NO", s.max_skew_ms(), s.error().c_str());
    }
  } else {
    json ss = json::array();
    for (const auto& s : e.sessions().sessions())
      ss.push_back({{"name", s.name()}, {"path", s.path()}, {"calibration", s.kind() == hair::v1::CAPTURE_KIND_CALIBRATION}, {"partial", s.partial()}});
    if (g_json) std::cout << json{{"ok", true}, {"sessions", ss}}.dump(2) << "\n";
    else for (const auto& s : ss) std::printf("%s%s\n", s["path"].get<std::string>().c_str(), s["partial"].get<bool>() ? "  (partial)" : "");
  }
  return 0;
}
