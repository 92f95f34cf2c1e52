#include "common/net/messages.h"

#include <array>

namespace hair::net {

const char* DeviceKindName(DeviceKind k) {
  switch (k) {
    case DeviceKind::kDepth: return "depth";
    case DeviceKind::kKinectRgb: return "kinect_rgb";
    case DeviceKind::kDslr: return "dslr";
    case DeviceKind::kIr: return "ir";
    case DeviceKind::kUnspecified: break;
  }
  return "unknown";
}

const char* StationStateName(StationState s) {
  switch (s) {
    case StationState::kStreaming: return "streaming";
    case StationState::kCapturing: return "capturing";
    case StationState::kError: return "error";
    case StationState::kLost: return "LOST";
    case StationState::kStarting: return "starting";
    case StationState::kUnspecified: break;
  }
  return "registered";
}

const char* JobStateName(JobState s) {
  switch (s) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kSucceeded: return "succeeded";
    case JobState::kFailed: return "failed";
    case JobState::kCancelled: return "cancelled";
    case JobState::kUnspecified: break;
  }
  return "unknown";
}

bool IsFinished(JobState s) { return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled; }

const char* PayloadName(const Payload& payload) {
  // In the order of the variant, with the names of envelope.proto's oneof fields.
  static constexpr std::array<const char*, std::variant_size_v<Payload>> kNames = {
      "none",           "hello",       "welcome",       "reject",     "heartbeat",    "clock_ping",    "clock_pong",    "capture_command",
      "capture_result", "preview",     "list_stations", "stations",   "capture",      "capture_reply", "list_sessions", "sessions",
      "calibrate",      "reconstruct", "job_started",   "job_status", "job_progress", "cancel_job",    "watch",         "error",
      "list_jobs",      "jobs"};
  return kNames[payload.index()];
}

}  // namespace hair::net
