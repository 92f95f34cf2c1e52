#include "server/service/capture_server.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <thread>
#include <optional>
#include <set>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/geometry/depth.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"
#include "common/net/convert.h"
#include "common/net/curve.h"
#include "server/calib/rig.h"
#include "server/pipeline/calibration_inputs.h"

namespace hair::service {
namespace {

struct Station {
  int id = 0;
  std::string peer;
  v1::Hello hello;
  v1::Heartbeat last;
  int64_t last_seen_ns = 0;
  bool lost = false;
};

struct StationResult {
  v1::CaptureResult result;
  std::vector<std::string> blobs;
  uint64_t wire_bytes = 0;
};

struct PendingCapture {
  std::string id;
  v1::CaptureRequest request;
  int64_t trigger_ns = 0;
  int64_t deadline_ns = 0;
  int64_t wall_ns = 0;
  std::string operator_peer;
  uint64_t operator_message = 0;
  std::set<int> asked;
  std::map<int, std::string> missing;  // station -> why
  std::map<int, StationResult> results;
};

}  // namespace

Status CaptureServerOptions::Validate() const {
  if (heartbeat_timeout_ms < 100) return InvalidArgument("heartbeat_timeout_ms must be at least 100");
  if (capture_timeout_ms < 500) return InvalidArgument("capture_timeout_ms must be at least 500");
  if (trigger_margin_ms < 10 || trigger_margin_ms > 10000) return InvalidArgument("trigger_margin_ms must be 10..10000");
  if (!insecure && keys_dir.empty())
    return InvalidArgument("no keys: give a keys folder (server.key, authorized_keys/stations, authorized_keys/operators; hair-keys rig makes one) "
                           "or run --insecure on a closed test bench");
  return Status::Ok();
}

// A calibrate job: runs on its own thread; the serving thread reads its progress under mu.
struct Job {
  std::string id;
  std::mutex mu;
  v1::JobState state = v1::JOB_STATE_QUEUED;
  std::string stage, message, result_path;
  double fraction = 0;
  std::atomic<bool> cancel{false};
  std::thread thread;
  void Set(v1::JobState s, const std::string& st, double f, const std::string& msg = {}) {
    std::lock_guard<std::mutex> l(mu);
    state = s, stage = st, fraction = f;
    if (!msg.empty()) message = msg;
  }
};

bool PlainName(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; });
}

struct CaptureServer::Impl {
  CaptureServerOptions o;
  std::map<std::string, std::unique_ptr<Job>> jobs;
  ~Impl() {
    for (auto& [id, j] : jobs) {
      j->cancel = true;
      if (j->thread.joinable()) j->thread.join();
    }
  }
  zmq::context_t ctx{1};
  zmq::socket_t stations{ctx, zmq::socket_type::router};
  zmq::socket_t operators{ctx, zmq::socket_type::router};
  std::map<int, Station> registry;
  std::map<std::string, PendingCapture> captures;
  uint64_t next_id = 1;
  uint64_t capture_counter = 0;
  std::unique_ptr<net::ZapHandler> zap;

  void Reply(zmq::socket_t& s, const std::string& peer, uint64_t reply_to, v1::Envelope e, const std::vector<std::string_view>& blobs = {}) {
    e.set_message_id(next_id++);
    e.set_reply_to(reply_to);
    if (Status st = net::Send(s, peer, std::move(e), blobs); !st.ok()) spdlog::warn("reply failed: {}", st.ToString());
  }
  void Reject(zmq::socket_t& s, const std::string& peer, uint64_t reply_to, v1::Reject::Reason reason, const std::string& why) {
    v1::Envelope e;
    e.mutable_reject()->set_reason(reason);
    e.mutable_reject()->set_message(why);
    Reply(s, peer, reply_to, e);
  }
  void Error(const std::string& peer, uint64_t reply_to, const std::string& why) {
    v1::Envelope e;
    e.mutable_error()->set_message(why);
    Reply(operators, peer, reply_to, e);
  }
  Station* ByPeer(const std::string& peer) {
    for (auto& [id, s] : registry)
      if (s.peer == peer) return &s;
    return nullptr;
  }

  void OnStation(net::WireMessage& m) {
    const v1::Envelope& e = m.envelope;
    const int64_t now = MonotonicNs();
    if (e.has_hello()) {
      int id = int(e.hello().station_id());
      auto it = registry.find(id);
      if (id < 1) return Reject(stations, m.peer, e.message_id(), v1::Reject::REASON_MALFORMED, "station id must be 1 or more");
      if (it != registry.end() && it->second.peer != m.peer && !it->second.lost) {
        spdlog::warn("refused a second station {} from {} (station {} is live at {})", id, e.hello().hostname(), id, it->second.hello.hostname());
        return Reject(stations, m.peer, e.message_id(), v1::Reject::REASON_DUPLICATE_STATION,
                      "station " + std::to_string(id) + " is already connected from " + it->second.hello.hostname() + "; give this node another --station");
      }
      bool resumed = it != registry.end();
      Station& s = registry[id];
      s.id = id;
      s.peer = m.peer;
      s.hello = e.hello();
      s.last_seen_ns = now;
      s.lost = false;
      spdlog::info("station {} {} from {} ({} devices)", id, resumed ? "resumed" : "registered", s.hello.hostname(), s.hello.devices_size());
      v1::Envelope w;
      w.mutable_welcome()->set_station_id(uint32_t(id));
      w.mutable_welcome()->set_server_version(HAIR_VERSION);
      w.mutable_welcome()->set_heartbeat_interval_ms(1000);
      return Reply(stations, m.peer, e.message_id(), w);
    }
    Station* s = ByPeer(m.peer);
    if (!s) {
      return Reject(stations, m.peer, e.message_id(), v1::Reject::REASON_UNSPECIFIED, "unknown station: say Hello first");
    }
    s->last_seen_ns = now;
    if (s->lost) {
      spdlog::info("station {} is back", s->id);
      s->lost = false;
    }
    switch (e.payload_case()) {
      case v1::Envelope::kHeartbeat:
        s->last = e.heartbeat();
        for (const auto& u : e.heartbeat().usb_events())
          spdlog::info("station {}: USB {} {}", s->id, u.attached() ? "attached" : "detached", u.description());
        break;
      case v1::Envelope::kClockPing: {
        v1::Envelope p;
        v1::ClockPong* pong = p.mutable_clock_pong();
        pong->set_sequence(e.clock_ping().sequence());
        pong->set_t1_node_ns(e.clock_ping().t1_node_ns());
        pong->set_t2_server_ns(now);
        pong->set_t3_server_ns(MonotonicNs());
        Reply(stations, m.peer, e.message_id(), p);
        break;
      }
      case v1::Envelope::kCaptureResult: {
        const auto& r = e.capture_result();
        auto c = captures.find(r.capture_id());
        if (c == captures.end()) {
          spdlog::warn("station {} sent a result for unknown or finished capture '{}'", s->id, r.capture_id());
          break;
        }
        if (int(r.blobs_size()) != int(m.blobs.size())) {
          c->second.missing[s->id] = "its result announced " + std::to_string(r.blobs_size()) + " blobs and carried " + std::to_string(m.blobs.size());
          break;
        }
        if (!r.ok()) {
          c->second.missing[s->id] = "the station failed: " + r.error();
          break;
        }
        StationResult sr;
        sr.result = r;
        sr.wire_bytes = e.ByteSizeLong();
        for (auto& b : m.blobs) {
          sr.blobs.emplace_back(static_cast<const char*>(b.data()), b.size());
          sr.wire_bytes += b.size();
        }
        c->second.results[s->id] = std::move(sr);
        break;
      }
      default:
        spdlog::warn("station {} sent an unexpected message; ignored", s->id);
    }
  }

  void StartCapture(const std::string& peer, const v1::Envelope& e) {
    const v1::CaptureRequest& req = e.capture();
    if (req.label().empty()) return Error(peer, e.message_id(), "capture needs a --label");
    auto name = SessionFolderName(WallClockNs(), req.label());
    if (!name.ok()) return Error(peer, e.message_id(), name.status().message());
    std::vector<int> live;
    for (auto& [id, s] : registry)
      if (!s.lost) live.push_back(id);
    if (live.empty()) return Error(peer, e.message_id(), "no station is connected; start hair-node on the station PCs");
    PendingCapture c;
    c.id = "cap-" + UtcCompact(WallClockNs()) + "-" + std::to_string(++capture_counter);
    c.request = req;
    if (c.request.depth_frames() == 0) c.request.set_depth_frames(8);
    c.trigger_ns = MonotonicNs() + int64_t(o.trigger_margin_ms) * 1'000'000;
    c.deadline_ns = c.trigger_ns + int64_t(o.capture_timeout_ms) * 1'000'000;
    c.wall_ns = WallClockNs();
    c.operator_peer = peer;
    c.operator_message = e.message_id();
    std::vector<int> expected = o.expected_stations;
    for (int id : expected)
      if (!registry.count(id) || registry[id].lost) c.missing[id] = registry.count(id) ? "lost (no heartbeat)" : "never connected";
    for (int id : live) {
      v1::Envelope cmd;
      v1::CaptureCommand* cc = cmd.mutable_capture_command();
      cc->set_capture_id(c.id);
      cc->set_kind(req.kind() == v1::CAPTURE_KIND_UNSPECIFIED ? v1::CAPTURE_KIND_HAIR : req.kind());
      cc->set_trigger_server_ns(c.trigger_ns);
      cc->set_depth_frames(c.request.depth_frames());
      cc->set_dslr(req.dslr());
      cc->set_label(req.label());
      Reply(stations, registry[id].peer, 0, cmd);
      c.asked.insert(id);
    }
    spdlog::info("capture {} '{}': {} stations, T in {} ms, {} frames", c.id, req.label(), live.size(), o.trigger_margin_ms, c.request.depth_frames());
    captures[c.id] = std::move(c);
  }

  // Writes the session of a capture that is complete or timed out, and answers the operator.
  void FinishCapture(PendingCapture& c) {
    const int64_t finish_start = MonotonicNs();
    for (int id : c.asked)
      if (!c.results.count(id) && !c.missing.count(id)) c.missing[id] = "no result within " + std::to_string(o.capture_timeout_ms) + " ms";
    v1::Envelope reply;
    v1::CaptureReply* cr = reply.mutable_capture_reply();
    cr->set_capture_id(c.id);
    auto fail = [&](const Status& s) {
      spdlog::error("capture {}: {}", c.id, s.ToString());
      Error(c.operator_peer, c.operator_message, "capture " + c.id + " could not be saved: " + s.ToString());
    };
    auto name = SessionFolderName(c.wall_ns, c.request.label());
    if (!name.ok()) return fail(name.status());
    auto writer = SessionWriter::Begin(o.session_root, *name);
    if (!writer.ok()) return fail(writer.status());
    SessionManifest m;
    m.capture_id = c.id;
    m.kind = c.request.kind() == v1::CAPTURE_KIND_CALIBRATION ? "CAPTURE_KIND_CALIBRATION" : "CAPTURE_KIND_HAIR";
    m.label = c.request.label();
    m.created_utc = UtcIso8601(c.wall_ns);
    m.software_version = std::string("hair-server ") + HAIR_VERSION;
    m.source = "rig";
    m.depth_unit_m = kSessionDepthUnitM;
    std::set<int> all = c.asked;
    for (auto& [id, why] : c.missing) all.insert(id);
    for (int id : all) {
      ManifestStation ms;
      ms.station_id = id;
      v1::StationSkew* sk = cr->add_skews();
      sk->set_station_id(uint32_t(id));
      auto rit = c.results.find(id);
      if (rit == c.results.end()) {
        ms.present = false;
        ms.missing_reason = c.missing.count(id) ? c.missing[id] : "no result";
        sk->set_present(false);
        sk->set_error(ms.missing_reason);
        m.stations.push_back(ms);
        continue;
      }
      const StationResult& r = rit->second;
      Status st = WriteStation(*writer, id, r);
      if (!st.ok()) {
        ms.present = false;
        ms.missing_reason = st.message();
        sk->set_present(false);
        sk->set_error(st.message());
        m.stations.push_back(ms);
        continue;
      }
      ms.present = true;
      ms.depth_frames = r.result.frames_size();
      ms.max_skew_ms = r.result.max_skew_ns() * 1e-6;
      for (const auto& f : r.result.frames()) ms.frame_skews_ms.push_back(f.skew_ns() * 1e-6);
      if (registry.count(id)) ms.clock_offset_ms = registry[id].last.clock_offset_ms();
      sk->set_present(true);
      sk->set_max_skew_ms(ms.max_skew_ms);
      m.stations.push_back(ms);
    }
    m.partial = false;
    for (const auto& s : m.stations) m.partial |= !s.present;
    auto dir = writer->Commit(m);
    if (!dir.ok()) return fail(dir.status());
    cr->set_session_path(std::filesystem::absolute(*dir).string());
    cr->set_trigger_to_disk_s((MonotonicNs() - c.trigger_ns) * 1e-9);
    uint64_t wire = 0;
    for (const auto& [id, r] : c.results) wire += r.wire_bytes;
    cr->set_wire_bytes(wire);
    cr->set_partial(m.partial);
    spdlog::info("capture {} saved to {}{}: last result {:.3f} s after T, written in {:.3f} s", c.id, dir->string(), m.partial ? " (partial)" : "",
                 (finish_start - c.trigger_ns) * 1e-9, (MonotonicNs() - finish_start) * 1e-9);
    Reply(operators, c.operator_peer, c.operator_message, reply);
  }

  Status WriteStation(SessionWriter& w, int id, const StationResult& r) {
    const std::string sd = StationFolder(id);
    for (int i = 0; i < r.result.blobs_size(); ++i) {
      const v1::BlobInfo& b = r.result.blobs(i);
      const std::string& bytes = r.blobs[size_t(i)];
      std::span<const uint8_t> span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
      if (b.name() == "depth") {
        if (b.depth_codec() != v1::DEPTH_CODEC_HAIR_LOSSLESS) return InvalidArgument("station " + std::to_string(id) + " sent depth in an unknown codec");
        const double unit = r.result.depth_unit_m();
        if (!(unit >= 1e-5 && unit <= 1e-2))
          return InvalidArgument("station " + std::to_string(id) + " sent depth in units of " + std::to_string(unit) + " m; expected 1e-5..1e-2 m");
        auto depth = DecodeDepthLossless(span, unit);
        if (!depth.ok()) return depth.status().WithContext("station " + std::to_string(id) + " depth");
        // One unit per session: a station that counts in other units is converted.
        if (std::abs(unit - kSessionDepthUnitM) > 1e-12) {
          for (uint16_t& d : depth->data) d = uint16_t(std::min(65535.0, std::round(d * unit / kSessionDepthUnitM)));
          depth->unit_m = kSessionDepthUnitM;
        }
        HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeDepthPng(*depth));
        HAIR_RETURN_IF_ERROR(w.AddFile(sd + "/depth.png", png));
      } else if (b.name() == "depth_count" || b.name() == "kinect_rgb" || b.name() == "ir") {
        HAIR_RETURN_IF_ERROR(w.AddFile(sd + "/" + b.name() + ".png", span));
      } else if (b.name() == "dslr") {
        HAIR_RETURN_IF_ERROR(w.AddFile(sd + "/dslr.jpg", span));
      } else {
        spdlog::warn("station {} sent an unknown blob '{}'; not stored", id, b.name());
      }
    }
    StationDevices dev;
    dev.station_id = id;
    if (registry.count(id)) {
      const v1::Hello& h = registry[id].hello;
      dev.hostname = h.hostname();
      for (const auto& d : h.devices()) dev.devices.push_back({net::DeviceKindName(d.kind()), d.driver(), d.serial(), d.model(), net::FromProto(d.factory_intrinsics())});
    }
    return w.AddFile(sd + "/device.json", StationDevicesToJson(dev));
  }

  void OnOperator(net::WireMessage& m) {
    const v1::Envelope& e = m.envelope;
    switch (e.payload_case()) {
      case v1::Envelope::kListStations: {
        v1::Envelope r;
        r.mutable_stations();  // an empty registry is still an answer
        const int64_t now = MonotonicNs();
        for (auto& [id, s] : registry) {
          v1::StationStatus* st = r.mutable_stations()->add_stations();
          st->set_station_id(uint32_t(id));
          st->set_host(s.hello.hostname());
          *st->mutable_devices() = s.hello.devices();
          st->set_state(s.lost ? v1::STATION_STATE_LOST : s.last.state());
          st->set_fps(s.last.fps());
          st->set_clock_offset_ms(s.last.clock_offset_ms());
          st->set_clock_drift_ppm(s.last.clock_drift_ppm());
          st->set_last_heartbeat_server_ns(s.last_seen_ns);
          st->set_last_heartbeat_age_ms((now - s.last_seen_ns) * 1e-6);
          st->set_frames_dropped(s.last.frames_dropped());
        }
        return Reply(operators, m.peer, e.message_id(), r);
      }
      case v1::Envelope::kCapture:
        return StartCapture(m.peer, e);
      case v1::Envelope::kListSessions: {
        v1::Envelope r;
        r.mutable_sessions();  // an empty store is still an answer
        for (const auto& p : ListSessions(o.session_root)) {
          auto man = ReadManifest(p);
          v1::SessionInfo* si = r.mutable_sessions()->add_sessions();
          si->set_name(p.filename().string());
          si->set_path(std::filesystem::absolute(p).string());
          if (man.ok()) {
            si->set_kind(man->IsCalibration() ? v1::CAPTURE_KIND_CALIBRATION : v1::CAPTURE_KIND_HAIR);
            si->set_partial(man->partial);
            si->set_created_utc(man->created_utc);
          }
        }
        return Reply(operators, m.peer, e.message_id(), r);
      }
      case v1::Envelope::kCalibrate:
        return StartCalibration(m.peer, e);
      case v1::Envelope::kJobStatus:
      case v1::Envelope::kCancelJob: {
        const std::string id = e.has_job_status() ? e.job_status().job_id() : e.cancel_job().job_id();
        auto it = jobs.find(id);
        if (it == jobs.end()) return Error(m.peer, e.message_id(), "no job '" + id + "' on this server (jobs do not outlive a server restart)");
        if (e.has_cancel_job()) it->second->cancel = true;
        v1::Envelope r;
        Job& j = *it->second;
        std::lock_guard<std::mutex> l(j.mu);
        v1::JobProgress* p = r.mutable_job_progress();
        p->set_job_id(j.id);
        p->set_state(j.state);
        p->set_stage(j.stage);
        p->set_fraction(j.fraction);
        p->set_message(j.message);
        p->set_result_path(j.result_path);
        return Reply(operators, m.peer, e.message_id(), r);
      }
      default:
        return Error(m.peer, e.message_id(), std::string("this server build does not run '") +
                                                  e.GetDescriptor()->FindFieldByNumber(e.payload_case())->name() +
                                                  "' requests yet; it serves list_stations, capture, list_sessions, calibrate, job_status and cancel_job");
    }
  }

  // calibrate: the named sessions of the store, checked here so that a mistake is answered at
  // once; the calibration itself runs on the job's thread.
  void StartCalibration(const std::string& peer, const v1::Envelope& e) {
    const v1::CalibrateRequest& req = e.calibrate();
    if (req.sessions().empty()) return Error(peer, e.message_id(), "calibrate needs at least one calibration session (hairctl sessions lists them)");
    for (const auto& [id, j] : jobs) {
      std::lock_guard<std::mutex> l(j->mu);
      if (j->state == v1::JOB_STATE_QUEUED || j->state == v1::JOB_STATE_RUNNING)
        return Error(peer, e.message_id(), "calibration job " + id + " is still running; wait for it or cancel it");
    }
    std::vector<std::filesystem::path> dirs;
    for (const auto& name : req.sessions()) {
      if (!PlainName(name)) return Error(peer, e.message_id(), "session '" + name + "': give the session's name as hairctl sessions lists it, not a path");
      const auto dir = o.session_root / name;
      auto man = ReadManifest(dir);
      if (!man.ok()) return Error(peer, e.message_id(), "session '" + name + "' is not in the store: " + man.status().message());
      if (!man->IsCalibration()) return Error(peer, e.message_id(), "session '" + name + "' is a hair session, not a calibration session");
      dirs.push_back(dir);
    }
    std::string out = req.output_name().empty() ? "rig-" + UtcIso8601(WallClockNs()) : req.output_name();
    std::replace(out.begin(), out.end(), ':', '-');
    if (out.size() > 5 && out.ends_with(".yaml")) out.resize(out.size() - 5);
    if (!PlainName(out)) return Error(peer, e.message_id(), "output name '" + req.output_name() + "': use letters, digits, '.', '-' and '_'");
    const auto dest = o.calibration_root / (out + ".yaml");
    if (std::filesystem::exists(dest)) return Error(peer, e.message_id(), dest.string() + " already exists; choose another --name");
    auto job = std::make_unique<Job>();
    job->id = "calibrate-" + std::to_string(next_id++);
    Job* j = job.get();
    j->result_path = std::filesystem::absolute(dest).string();
    spdlog::info("job {}: calibrating from {} sessions into {}", j->id, dirs.size(), dest.string());
    j->thread = std::thread([j, dirs, dest] {
      j->Set(v1::JOB_STATE_RUNNING, "finding the boards", 0);
      calib::RigCalibrationOptions ro;
      auto obs = pipeline::LoadRigObservations(dirs, ro.board, 2, [j](size_t done, size_t total) {
        j->Set(v1::JOB_STATE_RUNNING, "finding the boards (" + std::to_string(done) + " of " + std::to_string(total) + " images)", 0.8 * double(done) / double(total));
        return !j->cancel;
      });
      auto fail = [&](const Status& st) {
        const bool cancelled = st.code() == StatusCode::kCancelled;
        j->Set(cancelled ? v1::JOB_STATE_CANCELLED : v1::JOB_STATE_FAILED, cancelled ? "cancelled" : "failed", 1, st.ToString());
        spdlog::warn("job {}: {}", j->id, st.ToString());
      };
      if (!obs.ok()) return fail(obs.status());
      ro.progress = [j, fraction = 0.8](const std::string& step) mutable {
        j->Set(v1::JOB_STATE_RUNNING, step, fraction += 0.04);
        return !j->cancel;
      };
      auto r = calib::CalibrateRig(*obs, ro);
      if (!r.ok()) return fail(r.status());
      // Written beside its final name, then renamed: the store never holds half a file.
      std::error_code ec;
      std::filesystem::create_directories(dest.parent_path(), ec);
      const auto tmp = dest.parent_path() / ("." + dest.stem().string() + ".partial.yaml");
      if (Status st = WriteRigCalibration(tmp, r->rig); !st.ok()) return fail(st);
      std::filesystem::rename(tmp, dest, ec);
      if (ec) return fail(IoError("cannot move " + tmp.string() + " to " + dest.string() + ": " + ec.message()));
      std::string summary = r->report.BriefReport();
      for (const auto& s : r->report.steps) summary += "- " + s + "\n";
      j->Set(v1::JOB_STATE_SUCCEEDED, "done", 1, summary);
      spdlog::info("job {}: wrote {}", j->id, dest.string());
    });
    v1::Envelope r;
    r.mutable_job_started()->set_job_id(j->id);
    jobs.emplace(j->id, std::move(job));
    return Reply(operators, peer, e.message_id(), r);
  }

  void Tick() {
    const int64_t now = MonotonicNs();
    for (auto& [id, s] : registry) {
      if (!s.lost && now - s.last_seen_ns > int64_t(o.heartbeat_timeout_ms) * 1'000'000) {
        s.lost = true;
        spdlog::warn("station {} lost: no heartbeat for {} ms", id, o.heartbeat_timeout_ms);
      }
    }
    for (auto it = captures.begin(); it != captures.end();) {
      PendingCapture& c = it->second;
      bool all = true;
      for (int id : c.asked) all &= c.results.count(id) || c.missing.count(id);
      if (all || now > c.deadline_ns) {
        FinishCapture(c);
        it = captures.erase(it);
      } else {
        ++it;
      }
    }
  }
};

CaptureServer::CaptureServer(CaptureServerOptions options) : impl_(std::make_unique<Impl>()) { impl_->o = std::move(options); }
CaptureServer::~CaptureServer() = default;

Status CaptureServer::Bind() {
  HAIR_RETURN_IF_ERROR(impl_->o.Validate());
  try {
    for (zmq::socket_t* s : {&impl_->stations, &impl_->operators}) {
      s->set(zmq::sockopt::linger, 0);
      s->set(zmq::sockopt::router_mandatory, false);
    }
    if (!impl_->o.insecure) {
      const auto& dir = impl_->o.keys_dir;
      HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair server, net::ReadCurveKeyFile(dir / "server.key"));
      HAIR_ASSIGN_OR_RETURN(std::set<std::string> station_keys, net::ReadAuthorizedKeys(dir / "authorized_keys" / "stations"));
      HAIR_ASSIGN_OR_RETURN(std::set<std::string> operator_keys, net::ReadAuthorizedKeys(dir / "authorized_keys" / "operators"));
      impl_->zap = std::make_unique<net::ZapHandler>(impl_->ctx, std::map<std::string, std::set<std::string>>{
                                                                    {"stations", station_keys}, {"operators", operator_keys}});
      net::MakeCurveServer(impl_->stations, server, "stations");
      net::MakeCurveServer(impl_->operators, server, "operators");
      spdlog::info("CURVE on: {} station keys, {} operator keys admitted", station_keys.size(), operator_keys.size());
    } else {
      spdlog::warn("--insecure: plaintext sockets, any peer is accepted");
    }
    impl_->stations.bind(impl_->o.station_endpoint);
    impl_->operators.bind(impl_->o.operator_endpoint);
  } catch (const zmq::error_t& e) {
    return Status(StatusCode::kUnavailable, std::string("cannot bind ") + impl_->o.station_endpoint + " / " + impl_->o.operator_endpoint + ": " + e.what());
  }
  return Status::Ok();
}

std::string CaptureServer::bound_station_endpoint() const { return impl_->stations.get(zmq::sockopt::last_endpoint); }
std::string CaptureServer::bound_operator_endpoint() const { return impl_->operators.get(zmq::sockopt::last_endpoint); }

void CaptureServer::Run(const std::atomic<bool>& stop) {
  Impl& im = *impl_;
  while (!stop) {
    zmq::pollitem_t items[] = {{im.stations.handle(), 0, ZMQ_POLLIN, 0},
                               {im.operators.handle(), 0, ZMQ_POLLIN, 0},
                               {im.zap ? im.zap->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0}};
    net::PollOrInterrupted(items, im.zap ? 3 : 2, std::chrono::milliseconds(20));
    if (im.zap && (items[2].revents & ZMQ_POLLIN)) {
      std::string refused = im.zap->HandleOne();
      if (!refused.empty()) spdlog::warn("{}", refused);
    }
    for (int k = 0; k < 2; ++k) {
      if (!(items[k].revents & ZMQ_POLLIN)) continue;
      zmq::socket_t& sock = k == 0 ? im.stations : im.operators;
      auto received = net::Receive(sock, true, im.o.limits);
      if (auto* err = std::get_if<net::WireError>(&received)) {
        spdlog::warn("{} message dropped: {}", k == 0 ? "station" : "operator", err->status.ToString());
        if (!err->peer.empty()) im.Reject(sock, err->peer, 0, err->reason, err->status.message());
        continue;
      }
      auto& m = std::get<net::WireMessage>(received);
      if (k == 0) im.OnStation(m);
      else im.OnOperator(m);
    }
    im.Tick();
  }
}

}  // namespace hair::service
