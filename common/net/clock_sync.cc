#include "common/net/clock_sync.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace hair {

Status ClockSyncOptions::Validate() const {
  if (window < 1 || window > 100000) return InvalidArgument("clock sync: window must be 1..100000 samples");
  if (rtt_slack_ns < 0) return InvalidArgument("clock sync: rtt_slack_ns must not be negative");
  if (min_samples_for_drift < 2) return InvalidArgument("clock sync: min_samples_for_drift must be at least 2");
  if (min_drift_span_ns <= 0) return InvalidArgument("clock sync: min_drift_span_ns must be positive");
  if (!(step_threshold_ns > 0)) return InvalidArgument("clock sync: step_threshold_ns must be positive");
  return Status::Ok();
}

std::string ClockEstimate::BriefReport() const {
  if (!valid) return "no clock estimate yet";
  char buf[224];
  int n = std::snprintf(buf, sizeof(buf), "offset %.3f ms, drift %.2f ppm, min round trip %.3f ms (+-%.3f ms), %d/%d samples trusted",
                        offset_ns * 1e-6, drift * 1e6, min_round_trip_ns * 1e-6, error_bound_ns * 1e-6, trusted, samples);
  if (steps > 0 && n > 0 && n < int(sizeof(buf)))
    std::snprintf(buf + n, sizeof(buf) - size_t(n), ", %d clock step(s), the last %+.3f ms", steps, last_step_ns * 1e-6);
  return buf;
}

ClockEstimator::ClockEstimator(const ClockSyncOptions& options) : options_(options) { HAIR_CHECK(options_.Validate().ok()); }

Status ClockEstimator::AddSample(const ClockSample& s) {
  if (s.t4_node_ns < s.t1_node_ns) return InvalidArgument("clock sample: t4 is before t1 on the node clock");
  if (s.t3_server_ns < s.t2_server_ns) return InvalidArgument("clock sample: t3 is before t2 on the server clock");
  if (s.RoundTripNs() < 0) return InvalidArgument("clock sample: the server held the ping longer than the whole round trip");
  int steps = estimate_.steps;
  double last_step_ns = estimate_.last_step_ns;
  if (ShowsAStep(s)) {
    ++steps;
    last_step_ns = s.OffsetNs() - (double(estimate_.NodeToServer(int64_t(s.MidpointNodeNs()))) - s.MidpointNodeNs());
    window_.clear();
  }
  window_.push_back(s);
  while (int(window_.size()) > options_.window) window_.pop_front();
  Refit();
  estimate_.steps = steps;
  estimate_.last_step_ns = last_step_ns;
  return Status::Ok();
}

bool ClockEstimator::ShowsAStep(const ClockSample& s) const {
  if (!estimate_.valid || window_.empty()) return false;
  const double mid = s.MidpointNodeNs();
  const double predicted = double(estimate_.NodeToServer(int64_t(mid))) - mid;
  // A sample's own offset is off by at most half its round trip, the estimate's by its bound.
  return std::abs(s.OffsetNs() - predicted) > options_.step_threshold_ns + 0.5 * s.RoundTripNs() + estimate_.error_bound_ns;
}

void ClockEstimator::Refit() {
  ClockEstimate e;
  e.samples = int(window_.size());
  double min_rtt = 1e300;
  for (const auto& s : window_) min_rtt = std::min(min_rtt, s.RoundTripNs());
  std::vector<const ClockSample*> trusted;
  for (const auto& s : window_)
    if (s.RoundTripNs() <= min_rtt + options_.rtt_slack_ns) trusted.push_back(&s);
  e.trusted = int(trusted.size());
  e.min_round_trip_ns = min_rtt;
  e.error_bound_ns = 0.5 * min_rtt;
  e.valid = true;
  // Least squares of offset against node time over the trusted samples; with too few, or over
  // too short a span, the minimum-round-trip sample alone.
  double t0 = trusted.back()->MidpointNodeNs();
  double span = trusted.back()->MidpointNodeNs() - trusted.front()->MidpointNodeNs();
  e.reference_node_ns = t0;
  if (int(trusted.size()) >= options_.min_samples_for_drift && span >= options_.min_drift_span_ns) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = double(trusted.size());
    for (const ClockSample* s : trusted) {
      double x = s->MidpointNodeNs() - t0, y = s->OffsetNs();
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
    }
    double den = n * sxx - sx * sx;
    e.drift = den > 0 ? (n * sxy - sx * sy) / den : 0;
    e.offset_ns = (sy - e.drift * sx) / n;
  } else {
    const ClockSample* best = trusted.front();
    for (const ClockSample* s : trusted)
      if (s->RoundTripNs() < best->RoundTripNs()) best = s;
    e.offset_ns = best->OffsetNs();
    e.reference_node_ns = best->MidpointNodeNs();
    e.drift = 0;
  }
  estimate_ = e;
}

int64_t ClockEstimate::NodeToServer(int64_t node_ns) const {
  return node_ns + int64_t(std::llround(offset_ns + drift * (double(node_ns) - reference_node_ns)));
}

int64_t ClockEstimate::ServerToNode(int64_t server_ns) const {
  // server = node (1 + d) + offset - d ref  =>  node = (server - offset + d ref) / (1 + d)
  return int64_t(std::llround((double(server_ns) - offset_ns + drift * reference_node_ns) / (1 + drift)));
}

}  // namespace hair
