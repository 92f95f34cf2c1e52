// The JSON of the operator API's replies, one shape for both front ends: `hairctl --json` prints
// it and the web console's HTTP API (server/web) serves it.
#pragma once

#include <nlohmann/json.hpp>

#include "common/net/messages.h"

namespace hair::service {

// [{station, host, state, devices: [model...], fps, clock_offset_ms, clock_drift_ppm,
//   last_heartbeat_ago_ms, frames_dropped}]
nlohmann::json StationsJson(const net::ListStationsReply& reply);
// {capture_id, session, partial, skews: [{station, present, max_skew_ms, error}], wire_bytes, trigger_to_disk_s}
nlohmann::json CaptureJson(const net::CaptureReply& reply);
// [{name, path, calibration, partial, created_utc}]
nlohmann::json SessionsJson(const net::ListSessionsReply& reply);
// {job_id, state, stage, fraction, message, result}
nlohmann::json JobJson(const net::JobProgress& progress);
// [JobJson...]
nlohmann::json JobsJson(const net::ListJobsReply& reply);

}  // namespace hair::service
