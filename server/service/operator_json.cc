#include "server/service/operator_json.h"

namespace hair::service {

using nlohmann::json;

json StationsJson(const net::ListStationsReply& r) {
  json st = json::array();
  for (const auto& s : r.stations) {
    json devs = json::array();
    for (const auto& d : s.devices) devs.push_back(d.model);
    st.push_back({{"station", s.station_id},
                  {"host", s.host},
                  {"state", net::StationStateName(s.state)},
                  {"devices", devs},
                  {"fps", s.fps},
                  {"clock_offset_ms", s.clock_offset_ms},
                  {"clock_drift_ppm", s.clock_drift_ppm},
                  {"last_heartbeat_ago_ms", s.last_heartbeat_age_ms},
                  {"frames_dropped", s.frames_dropped}});
  }
  return st;
}

json CaptureJson(const net::CaptureReply& c) {
  json sk = json::array();
  for (const auto& s : c.skews) sk.push_back({{"station", s.station_id}, {"present", s.present}, {"max_skew_ms", s.max_skew_ms}, {"error", s.error}});
  return {{"capture_id", c.capture_id}, {"session", c.session_path},
          {"partial", c.partial},       {"skews", sk},
          {"wire_bytes", c.wire_bytes}, {"trigger_to_disk_s", c.trigger_to_disk_s}};
}

json SessionsJson(const net::ListSessionsReply& r) {
  json ss = json::array();
  for (const auto& s : r.sessions)
    ss.push_back({{"name", s.name},
                  {"path", s.path},
                  {"calibration", s.kind == net::CaptureKind::kCalibration},
                  {"partial", s.partial},
                  {"created_utc", s.created_utc}});
  return ss;
}

json JobJson(const net::JobProgress& p) {
  return {{"job_id", p.job_id},     {"state", net::JobStateName(p.state)}, {"stage", p.stage}, {"fraction", p.fraction}, {"message", p.message},
          {"result", p.result_path}};
}

json JobsJson(const net::ListJobsReply& r) {
  json js = json::array();
  for (const auto& p : r.jobs) js.push_back(JobJson(p));
  return js;
}

}  // namespace hair::service
