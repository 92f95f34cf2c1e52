#include "server/service/station_registry.h"

namespace hair::service {

Status StationRegistryOptions::Validate() const {
  if (heartbeat_timeout_ms < 100) return InvalidArgument("heartbeat_timeout_ms must be at least 100");
  return Status::Ok();
}

StationRegistry::StationRegistry(const StationRegistryOptions& options) : options_(options) {}

Admission StationRegistry::Admit(const std::string& peer, const net::Hello& hello, int64_t now_ns) {
  Admission a;
  const int id = hello.station_id;
  if (id < 1) {
    a.reject = {net::RejectReason::kMalformed, "station id must be 1 or more"};
    return a;
  }
  auto it = stations_.find(id);
  if (it != stations_.end() && it->second.peer != peer && !it->second.lost) {
    const bool same_process = hello.instance != 0 && hello.instance == it->second.hello.instance;
    if (!same_process) {
      a.reject = {net::RejectReason::kDuplicateStation,
                  "station " + std::to_string(id) + " is already connected from " + it->second.hello.hostname + "; give this node another --station"};
      return a;
    }
    a.handed_over = true;
  }
  a.admitted = true;
  a.resumed = it != stations_.end();
  RegisteredStation& s = stations_[id];
  s.id = id;
  s.peer = peer;
  s.hello = hello;
  s.last_seen_ns = now_ns;
  s.lost = false;
  return a;
}

const RegisteredStation* StationRegistry::Touch(const std::string& peer, int64_t now_ns, bool* came_back) {
  if (came_back) *came_back = false;
  for (auto& [id, s] : stations_) {
    if (s.peer != peer) continue;
    s.last_seen_ns = now_ns;
    if (came_back) *came_back = s.lost;
    s.lost = false;
    return &s;
  }
  return nullptr;
}

void StationRegistry::RecordHeartbeat(int station_id, const net::Heartbeat& heartbeat) {
  auto it = stations_.find(station_id);
  if (it != stations_.end()) it->second.last = heartbeat;
}

std::vector<int> StationRegistry::MarkSilentLost(int64_t now_ns) {
  std::vector<int> newly_lost;
  for (auto& [id, s] : stations_) {
    if (!s.lost && now_ns - s.last_seen_ns > int64_t(options_.heartbeat_timeout_ms) * 1'000'000) {
      s.lost = true;
      newly_lost.push_back(id);
    }
  }
  return newly_lost;
}

const RegisteredStation* StationRegistry::Find(int station_id) const {
  auto it = stations_.find(station_id);
  return it == stations_.end() ? nullptr : &it->second;
}

std::vector<int> StationRegistry::Live() const {
  std::vector<int> live;
  for (const auto& [id, s] : stations_)
    if (!s.lost) live.push_back(id);
  return live;
}

std::vector<int> StationRegistry::Registered() const {
  std::vector<int> ids;
  for (const auto& [id, s] : stations_) ids.push_back(id);
  return ids;
}

std::string StationRegistry::AbsenceReason(int station_id) const {
  const RegisteredStation* s = Find(station_id);
  if (!s) return "never connected";
  return s->lost ? "lost (no heartbeat)" : "";
}

net::ListStationsReply StationRegistry::Status(int64_t now_ns) const {
  net::ListStationsReply r;
  for (const auto& [id, s] : stations_) {
    net::StationStatus st;
    st.station_id = id;
    st.host = s.hello.hostname;
    st.devices = s.hello.devices;
    st.state = s.lost ? net::StationState::kLost : s.last.state;
    st.fps = s.last.fps;
    st.clock_offset_ms = s.last.clock_offset_ms;
    st.clock_drift_ppm = s.last.clock_drift_ppm;
    st.last_heartbeat_server_ns = s.last_seen_ns;
    st.last_heartbeat_age_ms = (now_ns - s.last_seen_ns) * 1e-6;
    st.frames_dropped = s.last.frames_dropped;
    r.stations.push_back(std::move(st));
  }
  return r;
}

}  // namespace hair::service
