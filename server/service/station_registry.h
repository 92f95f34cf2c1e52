// The station registry of hair-server (DESIGN §1, §4): who said Hello from which peer, their
// last heartbeat, which went silent, and the status table operators list. Pure: every call
// takes the server-clock time it happens at, so tests drive it with made-up times.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/messages.h"

namespace hair::service {

struct StationRegistryOptions {
  // A station silent for longer than this is marked lost, ms (100 or more).
  int heartbeat_timeout_ms = 3000;
  Status Validate() const;
};

struct RegisteredStation {
  int id = 0;
  std::string peer;  // ROUTER routing id of its socket
  net::Hello hello;
  net::Heartbeat last;  // the last heartbeat; default until the first one
  int64_t last_seen_ns = 0;
  bool lost = false;
};

// What became of a Hello: admitted (new, or a known station resumed) or refused with a reason.
struct Admission {
  bool admitted = false;
  bool resumed = false;  // the station was known already (reconnected, or back from lost)
  // The live station's own node process said hello on a new connection, which replaces the old
  // one: its socket reconnected, after a cut link, say.
  bool handed_over = false;
  net::Reject reject;    // why, when not admitted
};

class StationRegistry {
 public:
  explicit StationRegistry(const StationRegistryOptions& options = {});

  // A Hello from peer. A second live station with the same id from another peer is refused,
  // unless the hello carries the live station's own instance (the same node process on a new
  // connection), which takes the station over; a lost one, or the same peer, takes its place.
  Admission Admit(const std::string& peer, const net::Hello& hello, int64_t now_ns);
  // Any message from a registered peer: it was seen now, and a lost station is back.
  // Returns the station, or nullptr for a peer that never said Hello; *came_back says it was lost.
  const RegisteredStation* Touch(const std::string& peer, int64_t now_ns, bool* came_back = nullptr);
  // Keeps the heartbeat of a registered station (by id).
  void RecordHeartbeat(int station_id, const net::Heartbeat& heartbeat);
  // Marks stations silent past the timeout as lost; returns those newly lost.
  std::vector<int> MarkSilentLost(int64_t now_ns);

  const RegisteredStation* Find(int station_id) const;
  // Stations not lost, by id.
  std::vector<int> Live() const;
  // Every station that registered since the server started, lost or not, by id.
  std::vector<int> Registered() const;
  // Why a station is not live: "lost (no heartbeat)" or "never connected"; empty when live.
  std::string AbsenceReason(int station_id) const;
  // The status table, ages measured at now_ns. An empty registry is still an answer.
  net::ListStationsReply Status(int64_t now_ns) const;
  const StationRegistryOptions& options() const { return options_; }

 private:
  StationRegistryOptions options_;
  std::map<int, RegisteredStation> stations_;
};

}  // namespace hair::service
