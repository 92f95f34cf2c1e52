// Every wire message as a plain struct (DESIGN §4). The daemons and hairctl work on these;
// common/net/convert turns them into hair.v1 protobuf and back, and nothing else sees protobuf.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::net {

enum class DeviceKind { kUnspecified, kDepth, kKinectRgb, kDslr, kIr };
enum class CaptureKind { kUnspecified, kHair, kCalibration };
enum class StationState { kUnspecified, kStarting, kStreaming, kCapturing, kError, kLost };
enum class DepthCodec { kUnspecified, kRaw16, kPng16, kHairLossless };
enum class JobState { kUnspecified, kQueued, kRunning, kSucceeded, kFailed, kCancelled };
// Why the server refused a station or a request, or why a received message was dropped.
enum class RejectReason { kUnspecified, kVersionMismatch, kDuplicateStation, kUnauthorized, kMalformed, kTooLarge };

// "depth", "kinect_rgb", "dslr", "ir" (the names device.json uses), or "unknown".
const char* DeviceKindName(DeviceKind kind);
// "streaming", "capturing", "error", "LOST", "starting", or "registered" for unspecified.
const char* StationStateName(StationState state);
// "queued", "running", "succeeded", "failed", "cancelled", or "unknown".
const char* JobStateName(JobState state);
// True for succeeded, failed and cancelled.
bool IsFinished(JobState state);

// One device of a station, as the node found it.
struct DeviceDescription {
  DeviceKind kind = DeviceKind::kUnspecified;
  std::string driver;  // "openni2", "gphoto2", "v4l2", "sim"
  std::string uri;     // device URI, port or path
  std::string serial;
  std::string model;
  Intrinsics factory_intrinsics;
  bool operator==(const DeviceDescription&) const = default;
};

// Station -> server.
struct Hello {
  int station_id = 0;
  std::string hostname;
  std::string software_version;
  std::vector<DeviceDescription> devices;
  uint64_t instance = 0;  // drawn at the node's start, never 0; 0 = not sent
  bool operator==(const Hello&) const = default;
};

struct UsbEvent {
  bool attached = false;
  uint32_t vendor_id = 0;
  uint32_t product_id = 0;
  std::string description;
  int64_t node_time_ns = 0;
  bool operator==(const UsbEvent&) const = default;
};

struct Heartbeat {
  int station_id = 0;
  StationState state = StationState::kUnspecified;
  double fps = 0;
  uint32_t buffer_fill = 0;
  uint32_t buffer_capacity = 0;
  std::string last_error;
  uint64_t frames_dropped = 0;
  std::vector<UsbEvent> usb_events;
  // The node's current clock estimate: server = node + offset.
  double clock_offset_ms = 0;
  double clock_drift_ppm = 0;
  double clock_round_trip_ms = 0;
  bool operator==(const Heartbeat&) const = default;
};

struct ClockPing {
  int station_id = 0;
  uint64_t sequence = 0;
  int64_t t1_node_ns = 0;  // node clock when the ping left
  bool operator==(const ClockPing&) const = default;
};

// One frame the node chose, with its timestamps.
struct FrameStamp {
  DeviceKind kind = DeviceKind::kUnspecified;
  uint64_t device_timestamp_us = 0;
  int64_t server_time_ns = 0;
  int64_t skew_ns = 0;  // |t - T|
  bool operator==(const FrameStamp&) const = default;
};

// Describes one binary frame that follows the envelope.
struct BlobInfo {
  std::string name;        // "depth", "depth_count", "kinect_rgb", "dslr", "ir"
  std::string media_type;  // "image/png", "image/jpeg", "application/x-hair-depth"
  DepthCodec depth_codec = DepthCodec::kUnspecified;
  uint32_t width = 0;
  uint32_t height = 0;
  uint64_t size_bytes = 0;
  std::string sha256;
  bool operator==(const BlobInfo&) const = default;
};

struct CaptureResult {
  std::string capture_id;
  int station_id = 0;
  bool ok = false;
  std::string error;
  std::vector<FrameStamp> frames;
  int64_t max_skew_ns = 0;  // |t - T| of the frame nearest the trigger
  double depth_unit_m = 0;
  std::vector<BlobInfo> blobs;
  std::map<std::string, std::string> dslr_settings;  // iso, shutter, aperture, model
  bool operator==(const CaptureResult&) const = default;
};

// Low-rate, small preview image (its JPEG bytes travel in the next frame).
struct Preview {
  int station_id = 0;
  DeviceKind kind = DeviceKind::kUnspecified;
  uint32_t width = 0;
  uint32_t height = 0;
  int64_t server_time_ns = 0;
  bool operator==(const Preview&) const = default;
};

// Server -> station.
struct Welcome {
  int station_id = 0;
  std::string server_version;
  uint32_t heartbeat_interval_ms = 0;
  bool operator==(const Welcome&) const = default;
};

struct Reject {
  RejectReason reason = RejectReason::kUnspecified;
  std::string message;
  bool operator==(const Reject&) const = default;
};

struct ClockPong {
  uint64_t sequence = 0;
  int64_t t1_node_ns = 0;    // echoed
  int64_t t2_server_ns = 0;  // server clock when the ping arrived
  int64_t t3_server_ns = 0;  // server clock when the pong left
  bool operator==(const ClockPong&) const = default;
};

struct CaptureCommand {
  std::string capture_id;
  CaptureKind kind = CaptureKind::kUnspecified;
  int64_t trigger_server_ns = 0;
  uint32_t depth_frames = 0;  // frames to average in the temporal filter (§3.2.2)
  bool dslr = false;
  std::string label;
  bool operator==(const CaptureCommand&) const = default;
};

// Operator <-> server.
struct ListStationsRequest {
  bool operator==(const ListStationsRequest&) const = default;
};

struct StationStatus {
  int station_id = 0;
  std::string host;
  std::vector<DeviceDescription> devices;
  StationState state = StationState::kUnspecified;
  double fps = 0;
  double clock_offset_ms = 0;
  double clock_drift_ppm = 0;
  int64_t last_heartbeat_server_ns = 0;  // server clock of the last message from the station
  double last_heartbeat_age_ms = 0;      // how long ago that was when the server replied
  uint64_t frames_dropped = 0;           // depth frames the station's camera skipped since it started
  bool operator==(const StationStatus&) const = default;
};

struct ListStationsReply {
  std::vector<StationStatus> stations;
  bool operator==(const ListStationsReply&) const = default;
};

struct CaptureRequest {
  std::string label;
  CaptureKind kind = CaptureKind::kUnspecified;
  uint32_t depth_frames = 0;
  bool dslr = false;
  bool operator==(const CaptureRequest&) const = default;
};

struct StationSkew {
  int station_id = 0;
  bool present = false;
  double max_skew_ms = 0;
  std::string error;
  bool operator==(const StationSkew&) const = default;
};

struct CaptureReply {
  std::string capture_id;
  std::string session_path;
  bool partial = false;
  std::vector<StationSkew> skews;
  uint64_t wire_bytes = 0;       // bytes the stations' results carried (envelopes and blobs)
  double trigger_to_disk_s = 0;  // from the trigger time T to the session committed
  bool operator==(const CaptureReply&) const = default;
};

struct ListSessionsRequest {
  bool operator==(const ListSessionsRequest&) const = default;
};

struct SessionInfo {
  std::string name;
  std::string path;
  CaptureKind kind = CaptureKind::kUnspecified;
  bool partial = false;
  std::string created_utc;
  bool operator==(const SessionInfo&) const = default;
};

struct ListSessionsReply {
  std::vector<SessionInfo> sessions;
  bool operator==(const ListSessionsReply&) const = default;
};

struct CalibrateRequest {
  std::vector<std::string> sessions;
  std::string output_name;
  bool operator==(const CalibrateRequest&) const = default;
};

struct ReconstructRequest {
  std::string session;
  std::string calibration;
  // Reconstruct from the operator's strand annotations of the session (the server's annotation
  // store, <annotation_root>/<session>.json) instead of the automatic 2D strands.
  bool with_annotations = false;
  bool operator==(const ReconstructRequest&) const = default;
};

struct JobStarted {
  std::string job_id;
  bool operator==(const JobStarted&) const = default;
};

struct JobStatusRequest {
  std::string job_id;
  bool operator==(const JobStatusRequest&) const = default;
};

struct JobProgress {
  std::string job_id;
  JobState state = JobState::kUnspecified;
  std::string stage;
  double fraction = 0;
  std::string message;
  std::string result_path;
  bool operator==(const JobProgress&) const = default;
};

struct CancelJobRequest {
  std::string job_id;
  bool operator==(const CancelJobRequest&) const = default;
};

struct WatchRequest {
  bool operator==(const WatchRequest&) const = default;
};

// A request the server could not carry out. code says what kind of failure it was (not found,
// invalid, a precondition, unavailable ...), so front ends can answer in kind (the web console's
// HTTP status); a peer that sends none reads as kFailedPrecondition.
struct ErrorReply {
  std::string message;
  StatusCode code = StatusCode::kFailedPrecondition;
  bool operator==(const ErrorReply&) const = default;
};

struct ListJobsRequest {
  bool operator==(const ListJobsRequest&) const = default;
};

// Every job of the server, in the order they were started.
struct ListJobsReply {
  std::vector<JobProgress> jobs;
  bool operator==(const ListJobsReply&) const = default;
};

// The payload of one envelope; monostate only for a message that carries none.
using Payload =
    std::variant<std::monostate, Hello, Welcome, Reject, Heartbeat, ClockPing, ClockPong, CaptureCommand, CaptureResult, Preview, ListStationsRequest,
                 ListStationsReply, CaptureRequest, CaptureReply, ListSessionsRequest, ListSessionsReply, CalibrateRequest, ReconstructRequest,
                 JobStarted, JobStatusRequest, JobProgress, CancelJobRequest, WatchRequest, ErrorReply, ListJobsRequest, ListJobsReply>;

// One message on the wire, without its blobs. The protocol version is set and checked by the wire.
struct Message {
  uint64_t message_id = 0;
  uint64_t reply_to = 0;
  Payload payload;
  bool operator==(const Message&) const = default;
};

// The payload's name as the protocol spells it ("hello", "capture_result", ...; "none").
const char* PayloadName(const Payload& payload);

}  // namespace hair::net
