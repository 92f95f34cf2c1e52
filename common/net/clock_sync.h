// Clock sync maths: the NTP-style four-timestamp exchange between a station and the server.
// Offset and drift come from the minimum-round-trip samples of a sliding window.
#pragma once

#include <cstdint>
#include <deque>
#include <string>

#include "common/core/status.h"

namespace hair {

// One exchange: the node sends at t1 (node clock), the server receives at t2 and replies at t3
// (server clock), the node receives at t4 (node clock).
struct ClockSample {
  int64_t t1_node_ns = 0;
  int64_t t2_server_ns = 0;
  int64_t t3_server_ns = 0;
  int64_t t4_node_ns = 0;
  // server - node at the midpoint, exact when the two directions take equal time.
  double OffsetNs() const { return 0.5 * double((t2_server_ns - t1_node_ns) + (t3_server_ns - t4_node_ns)); }
  // Time on the wire, both ways.
  double RoundTripNs() const { return double((t4_node_ns - t1_node_ns) - (t3_server_ns - t2_server_ns)); }
  double MidpointNodeNs() const { return 0.5 * double(t1_node_ns + t4_node_ns); }
};

struct ClockSyncOptions {
  // Samples kept, newest last; at one ping a second this is about a minute.
  int window = 64;
  // Samples whose round trip exceeds the window's minimum by more than this are not trusted, ns.
  double rtt_slack_ns = 200e3;
  // Fewer trusted samples than this, or a span shorter than min_drift_span_ns: drift is taken as 0.
  int min_samples_for_drift = 6;
  double min_drift_span_ns = 5e9;
  // A sample whose offset is farther from the estimate than its own and the estimate's error
  // bounds allow, by more than this, shows a step of the node clock: the window restarts from
  // it, ns (> 0).
  double step_threshold_ns = 5e6;
  Status Validate() const;
};

struct ClockEstimate {
  bool valid = false;
  // server_ns = node_ns + offset_ns + drift * (node_ns - reference_node_ns)
  double offset_ns = 0;
  double drift = 0;  // d(server - node) / d(node), dimensionless; a node clock 1 ppm fast gives -1e-6
  double reference_node_ns = 0;
  double min_round_trip_ns = 0;
  // Half the minimum round trip: the worst-case offset error if all the delay was one way.
  double error_bound_ns = 0;
  int samples = 0, trusted = 0;
  // Steps of the node clock seen (each restarted the window), and the change of offset the last
  // one brought, ns (a node clock that jumps 1 s ahead gives -1e9).
  int steps = 0;
  double last_step_ns = 0;
  std::string BriefReport() const;
  // Maps a node-clock time to the server clock, and back.
  int64_t NodeToServer(int64_t node_ns) const;
  int64_t ServerToNode(int64_t server_ns) const;
};

class ClockEstimator {
 public:
  explicit ClockEstimator(const ClockSyncOptions& options = {});
  // Refuses samples whose timestamps run backwards. A sample that shows a step of the node
  // clock (a clock that jumped) restarts the window from itself.
  Status AddSample(const ClockSample& s);
  const ClockEstimate& estimate() const { return estimate_; }
  int64_t NodeToServer(int64_t node_ns) const { return estimate_.NodeToServer(node_ns); }
  int64_t ServerToNode(int64_t server_ns) const { return estimate_.ServerToNode(server_ns); }

 private:
  void Refit();
  // True when s cannot be explained by the estimate and the two error bounds.
  bool ShowsAStep(const ClockSample& s) const;
  ClockSyncOptions options_;
  std::deque<ClockSample> window_;
  ClockEstimate estimate_;
};

}  // namespace hair
