#include "common/net/convert.h"

#include <algorithm>
#include <limits>

namespace hair::net {
namespace {

// The plain enums list the proto values in order, so a value converts by number; a number this
// build does not know (a newer peer) becomes kUnspecified.
template <typename Plain>
Plain EnumFromProto(int value, Plain last) {
  return value >= 0 && value <= int(last) ? Plain(value) : Plain(0);
}

// Station ids travel as uint32; ours are ints.
Result<int> StationIdFromProto(uint32_t id, const char* where) {
  if (id > uint32_t(std::numeric_limits<int>::max()))
    return InvalidArgument(std::string(where) + ": station id " + std::to_string(id) + " is out of range");
  return int(id);
}

v1::DeviceDescription DeviceToProto(const DeviceDescription& d) {
  v1::DeviceDescription p;
  p.set_kind(v1::DeviceKind(d.kind));
  p.set_driver(d.driver);
  p.set_uri(d.uri);
  p.set_serial(d.serial);
  p.set_model(d.model);
  *p.mutable_factory_intrinsics() = ToProto(d.factory_intrinsics);
  return p;
}

DeviceDescription DeviceFromProto(const v1::DeviceDescription& p) {
  return {EnumFromProto(p.kind(), DeviceKind::kIr), p.driver(), p.uri(), p.serial(), p.model(), FromProto(p.factory_intrinsics())};
}

template <typename Proto>
std::vector<DeviceDescription> DevicesFromProto(const Proto& devices) {
  std::vector<DeviceDescription> out;
  for (const auto& d : devices) out.push_back(DeviceFromProto(d));
  return out;
}

// One overload per payload: fills the envelope's oneof.
void Fill(v1::Envelope&, const std::monostate&) {}
void Fill(v1::Envelope& e, const Hello& m) {
  v1::Hello* p = e.mutable_hello();
  p->set_station_id(uint32_t(m.station_id));
  p->set_hostname(m.hostname);
  p->set_software_version(m.software_version);
  for (const auto& d : m.devices) *p->add_devices() = DeviceToProto(d);
  p->set_instance(m.instance);
}
void Fill(v1::Envelope& e, const Welcome& m) {
  v1::Welcome* p = e.mutable_welcome();
  p->set_station_id(uint32_t(m.station_id));
  p->set_server_version(m.server_version);
  p->set_heartbeat_interval_ms(m.heartbeat_interval_ms);
}
void Fill(v1::Envelope& e, const Reject& m) {
  e.mutable_reject()->set_reason(v1::Reject::Reason(m.reason));
  e.mutable_reject()->set_message(m.message);
}
void Fill(v1::Envelope& e, const Heartbeat& m) {
  v1::Heartbeat* p = e.mutable_heartbeat();
  p->set_station_id(uint32_t(m.station_id));
  p->set_state(v1::StationState(m.state));
  p->set_fps(m.fps);
  p->set_buffer_fill(m.buffer_fill);
  p->set_buffer_capacity(m.buffer_capacity);
  p->set_last_error(m.last_error);
  p->set_frames_dropped(m.frames_dropped);
  for (const auto& u : m.usb_events) {
    v1::UsbEvent* q = p->add_usb_events();
    q->set_attached(u.attached);
    q->set_vendor_id(u.vendor_id);
    q->set_product_id(u.product_id);
    q->set_description(u.description);
    q->set_node_time_ns(u.node_time_ns);
  }
  p->set_clock_offset_ms(m.clock_offset_ms);
  p->set_clock_drift_ppm(m.clock_drift_ppm);
  p->set_clock_round_trip_ms(m.clock_round_trip_ms);
}
void Fill(v1::Envelope& e, const ClockPing& m) {
  v1::ClockPing* p = e.mutable_clock_ping();
  p->set_station_id(uint32_t(m.station_id));
  p->set_sequence(m.sequence);
  p->set_t1_node_ns(m.t1_node_ns);
}
void Fill(v1::Envelope& e, const ClockPong& m) {
  v1::ClockPong* p = e.mutable_clock_pong();
  p->set_sequence(m.sequence);
  p->set_t1_node_ns(m.t1_node_ns);
  p->set_t2_server_ns(m.t2_server_ns);
  p->set_t3_server_ns(m.t3_server_ns);
}
void Fill(v1::Envelope& e, const CaptureCommand& m) {
  v1::CaptureCommand* p = e.mutable_capture_command();
  p->set_capture_id(m.capture_id);
  p->set_kind(v1::CaptureKind(m.kind));
  p->set_trigger_server_ns(m.trigger_server_ns);
  p->set_depth_frames(m.depth_frames);
  p->set_dslr(m.dslr);
  p->set_label(m.label);
}
void Fill(v1::Envelope& e, const CaptureResult& m) {
  v1::CaptureResult* p = e.mutable_capture_result();
  p->set_capture_id(m.capture_id);
  p->set_station_id(uint32_t(m.station_id));
  p->set_ok(m.ok);
  p->set_error(m.error);
  for (const auto& f : m.frames) {
    v1::FrameStamp* q = p->add_frames();
    q->set_kind(v1::DeviceKind(f.kind));
    q->set_device_timestamp_us(f.device_timestamp_us);
    q->set_server_time_ns(f.server_time_ns);
    q->set_skew_ns(f.skew_ns);
  }
  p->set_max_skew_ns(m.max_skew_ns);
  p->set_depth_unit_m(m.depth_unit_m);
  for (const auto& b : m.blobs) {
    v1::BlobInfo* q = p->add_blobs();
    q->set_name(b.name);
    q->set_media_type(b.media_type);
    q->set_depth_codec(v1::DepthCodec(b.depth_codec));
    q->set_width(b.width);
    q->set_height(b.height);
    q->set_size_bytes(b.size_bytes);
    q->set_sha256(b.sha256);
  }
  for (const auto& [k, v] : m.dslr_settings) (*p->mutable_dslr_settings())[k] = v;
}
void Fill(v1::Envelope& e, const Preview& m) {
  v1::Preview* p = e.mutable_preview();
  p->set_station_id(uint32_t(m.station_id));
  p->set_kind(v1::DeviceKind(m.kind));
  p->set_width(m.width);
  p->set_height(m.height);
  p->set_server_time_ns(m.server_time_ns);
}
void Fill(v1::Envelope& e, const ListStationsRequest&) { e.mutable_list_stations(); }
void Fill(v1::Envelope& e, const ListStationsReply& m) {
  v1::ListStationsReply* p = e.mutable_stations();  // an empty list is still an answer
  for (const auto& s : m.stations) {
    v1::StationStatus* q = p->add_stations();
    q->set_station_id(uint32_t(s.station_id));
    q->set_host(s.host);
    for (const auto& d : s.devices) *q->add_devices() = DeviceToProto(d);
    q->set_state(v1::StationState(s.state));
    q->set_fps(s.fps);
    q->set_clock_offset_ms(s.clock_offset_ms);
    q->set_clock_drift_ppm(s.clock_drift_ppm);
    q->set_last_heartbeat_server_ns(s.last_heartbeat_server_ns);
    q->set_last_heartbeat_age_ms(s.last_heartbeat_age_ms);
    q->set_frames_dropped(s.frames_dropped);
  }
}
void Fill(v1::Envelope& e, const CaptureRequest& m) {
  v1::CaptureRequest* p = e.mutable_capture();
  p->set_label(m.label);
  p->set_kind(v1::CaptureKind(m.kind));
  p->set_depth_frames(m.depth_frames);
  p->set_dslr(m.dslr);
}
void Fill(v1::Envelope& e, const CaptureReply& m) {
  v1::CaptureReply* p = e.mutable_capture_reply();
  p->set_capture_id(m.capture_id);
  p->set_session_path(m.session_path);
  p->set_partial(m.partial);
  for (const auto& s : m.skews) {
    v1::StationSkew* q = p->add_skews();
    q->set_station_id(uint32_t(s.station_id));
    q->set_present(s.present);
    q->set_max_skew_ms(s.max_skew_ms);
    q->set_error(s.error);
  }
  p->set_wire_bytes(m.wire_bytes);
  p->set_trigger_to_disk_s(m.trigger_to_disk_s);
}
void Fill(v1::Envelope& e, const ListSessionsRequest&) { e.mutable_list_sessions(); }
void Fill(v1::Envelope& e, const ListSessionsReply& m) {
  v1::ListSessionsReply* p = e.mutable_sessions();  // an empty store is still an answer
  for (const auto& s : m.sessions) {
    v1::SessionInfo* q = p->add_sessions();
    q->set_name(s.name);
    q->set_path(s.path);
    q->set_kind(v1::CaptureKind(s.kind));
    q->set_partial(s.partial);
    q->set_created_utc(s.created_utc);
  }
}
void Fill(v1::Envelope& e, const CalibrateRequest& m) {
  v1::CalibrateRequest* p = e.mutable_calibrate();
  for (const auto& s : m.sessions) p->add_sessions(s);
  p->set_output_name(m.output_name);
}
void Fill(v1::Envelope& e, const ReconstructRequest& m) {
  e.mutable_reconstruct()->set_session(m.session);
  e.mutable_reconstruct()->set_calibration(m.calibration);
  e.mutable_reconstruct()->set_with_annotations(m.with_annotations);
}
void Fill(v1::Envelope& e, const JobStarted& m) { e.mutable_job_started()->set_job_id(m.job_id); }
void Fill(v1::Envelope& e, const JobStatusRequest& m) { e.mutable_job_status()->set_job_id(m.job_id); }
void FillJob(v1::JobProgress* p, const JobProgress& m) {
  p->set_job_id(m.job_id);
  p->set_state(v1::JobState(m.state));
  p->set_stage(m.stage);
  p->set_fraction(m.fraction);
  p->set_message(m.message);
  p->set_result_path(m.result_path);
}
void Fill(v1::Envelope& e, const JobProgress& m) { FillJob(e.mutable_job_progress(), m); }
void Fill(v1::Envelope& e, const ListJobsRequest&) { e.mutable_list_jobs(); }
void Fill(v1::Envelope& e, const ListJobsReply& m) {
  v1::ListJobsReply* p = e.mutable_jobs();  // no jobs is still an answer
  for (const auto& j : m.jobs) FillJob(p->add_jobs(), j);
}
void Fill(v1::Envelope& e, const CancelJobRequest& m) { e.mutable_cancel_job()->set_job_id(m.job_id); }
void Fill(v1::Envelope& e, const WatchRequest&) { e.mutable_watch(); }
void Fill(v1::Envelope& e, const ErrorReply& m) {
  e.mutable_error()->set_message(m.message);
  e.mutable_error()->set_code(static_cast<int32_t>(m.code));
}

StatusCode ErrorCodeFromProto(int32_t code) {
  if (code <= static_cast<int32_t>(StatusCode::kOk) || code > static_cast<int32_t>(StatusCode::kCancelled)) return StatusCode::kFailedPrecondition;
  return static_cast<StatusCode>(code);
}

JobProgress JobFromProto(const v1::JobProgress& p) {
  return JobProgress{p.job_id(), EnumFromProto(p.state(), JobState::kCancelled), p.stage(), p.fraction(), p.message(), p.result_path()};
}

Result<Payload> PayloadFromProto(const v1::Envelope& e) {
  using E = v1::Envelope;
  switch (e.payload_case()) {
    case E::kHello: {
      const auto& p = e.hello();
      HAIR_ASSIGN_OR_RETURN(int id, StationIdFromProto(p.station_id(), "hello"));
      return Payload(Hello{id, p.hostname(), p.software_version(), DevicesFromProto(p.devices()), p.instance()});
    }
    case E::kWelcome: {
      const auto& p = e.welcome();
      HAIR_ASSIGN_OR_RETURN(int id, StationIdFromProto(p.station_id(), "welcome"));
      return Payload(Welcome{id, p.server_version(), p.heartbeat_interval_ms()});
    }
    case E::kReject: return Payload(Reject{EnumFromProto(e.reject().reason(), RejectReason::kTooLarge), e.reject().message()});
    case E::kHeartbeat: {
      const auto& p = e.heartbeat();
      Heartbeat m;
      HAIR_ASSIGN_OR_RETURN(m.station_id, StationIdFromProto(p.station_id(), "heartbeat"));
      m.state = EnumFromProto(p.state(), StationState::kLost);
      m.fps = p.fps();
      m.buffer_fill = p.buffer_fill();
      m.buffer_capacity = p.buffer_capacity();
      m.last_error = p.last_error();
      m.frames_dropped = p.frames_dropped();
      for (const auto& u : p.usb_events()) m.usb_events.push_back({u.attached(), u.vendor_id(), u.product_id(), u.description(), u.node_time_ns()});
      m.clock_offset_ms = p.clock_offset_ms();
      m.clock_drift_ppm = p.clock_drift_ppm();
      m.clock_round_trip_ms = p.clock_round_trip_ms();
      return Payload(std::move(m));
    }
    case E::kClockPing: {
      const auto& p = e.clock_ping();
      HAIR_ASSIGN_OR_RETURN(int id, StationIdFromProto(p.station_id(), "clock_ping"));
      return Payload(ClockPing{id, p.sequence(), p.t1_node_ns()});
    }
    case E::kClockPong: {
      const auto& p = e.clock_pong();
      return Payload(ClockPong{p.sequence(), p.t1_node_ns(), p.t2_server_ns(), p.t3_server_ns()});
    }
    case E::kCaptureCommand: {
      const auto& p = e.capture_command();
      return Payload(CaptureCommand{p.capture_id(), EnumFromProto(p.kind(), CaptureKind::kCalibration), p.trigger_server_ns(), p.depth_frames(),
                                    p.dslr(), p.label()});
    }
    case E::kCaptureResult: {
      const auto& p = e.capture_result();
      CaptureResult m;
      m.capture_id = p.capture_id();
      HAIR_ASSIGN_OR_RETURN(m.station_id, StationIdFromProto(p.station_id(), "capture_result"));
      m.ok = p.ok();
      m.error = p.error();
      for (const auto& f : p.frames())
        m.frames.push_back({EnumFromProto(f.kind(), DeviceKind::kIr), f.device_timestamp_us(), f.server_time_ns(), f.skew_ns()});
      m.max_skew_ns = p.max_skew_ns();
      m.depth_unit_m = p.depth_unit_m();
      for (const auto& b : p.blobs())
        m.blobs.push_back(
            {b.name(), b.media_type(), EnumFromProto(b.depth_codec(), DepthCodec::kHairLossless), b.width(), b.height(), b.size_bytes(), b.sha256()});
      for (const auto& [k, v] : p.dslr_settings()) m.dslr_settings[k] = v;
      return Payload(std::move(m));
    }
    case E::kPreview: {
      const auto& p = e.preview();
      HAIR_ASSIGN_OR_RETURN(int id, StationIdFromProto(p.station_id(), "preview"));
      return Payload(Preview{id, EnumFromProto(p.kind(), DeviceKind::kIr), p.width(), p.height(), p.server_time_ns()});
    }
    case E::kListStations: return Payload(ListStationsRequest{});
    case E::kStations: {
      ListStationsReply m;
      for (const auto& s : e.stations().stations()) {
        StationStatus q;
        HAIR_ASSIGN_OR_RETURN(q.station_id, StationIdFromProto(s.station_id(), "stations"));
        q.host = s.host();
        q.devices = DevicesFromProto(s.devices());
        q.state = EnumFromProto(s.state(), StationState::kLost);
        q.fps = s.fps();
        q.clock_offset_ms = s.clock_offset_ms();
        q.clock_drift_ppm = s.clock_drift_ppm();
        q.last_heartbeat_server_ns = s.last_heartbeat_server_ns();
        q.last_heartbeat_age_ms = s.last_heartbeat_age_ms();
        q.frames_dropped = s.frames_dropped();
        m.stations.push_back(std::move(q));
      }
      return Payload(std::move(m));
    }
    case E::kCapture: {
      const auto& p = e.capture();
      return Payload(CaptureRequest{p.label(), EnumFromProto(p.kind(), CaptureKind::kCalibration), p.depth_frames(), p.dslr()});
    }
    case E::kCaptureReply: {
      const auto& p = e.capture_reply();
      CaptureReply m{p.capture_id(), p.session_path(), p.partial(), {}, p.wire_bytes(), p.trigger_to_disk_s()};
      for (const auto& s : p.skews()) {
        HAIR_ASSIGN_OR_RETURN(int id, StationIdFromProto(s.station_id(), "capture_reply"));
        m.skews.push_back({id, s.present(), s.max_skew_ms(), s.error()});
      }
      return Payload(std::move(m));
    }
    case E::kListSessions: return Payload(ListSessionsRequest{});
    case E::kSessions: {
      ListSessionsReply m;
      for (const auto& s : e.sessions().sessions())
        m.sessions.push_back({s.name(), s.path(), EnumFromProto(s.kind(), CaptureKind::kCalibration), s.partial(), s.created_utc()});
      return Payload(std::move(m));
    }
    case E::kCalibrate:
      return Payload(CalibrateRequest{{e.calibrate().sessions().begin(), e.calibrate().sessions().end()}, e.calibrate().output_name()});
    case E::kReconstruct:
      return Payload(ReconstructRequest{e.reconstruct().session(), e.reconstruct().calibration(), e.reconstruct().with_annotations()});
    case E::kJobStarted: return Payload(JobStarted{e.job_started().job_id()});
    case E::kJobStatus: return Payload(JobStatusRequest{e.job_status().job_id()});
    case E::kJobProgress: return Payload(JobFromProto(e.job_progress()));
    case E::kCancelJob: return Payload(CancelJobRequest{e.cancel_job().job_id()});
    case E::kWatch: return Payload(WatchRequest{});
    case E::kError: return Payload(ErrorReply{e.error().message(), ErrorCodeFromProto(e.error().code())});
    case E::kListJobs: return Payload(ListJobsRequest{});
    case E::kJobs: {
      ListJobsReply m;
      for (const auto& j : e.jobs().jobs()) m.jobs.push_back(JobFromProto(j));
      return Payload(std::move(m));
    }
    case E::PAYLOAD_NOT_SET: break;
  }
  return DataLoss("envelope carries no payload this build knows (payload field " + std::to_string(int(e.payload_case())) + ")");
}

}  // namespace

v1::Intrinsics ToProto(const Intrinsics& k) {
  v1::Intrinsics p;
  p.set_width(uint32_t(k.width));
  p.set_height(uint32_t(k.height));
  p.set_fx(k.fx);
  p.set_fy(k.fy);
  p.set_cx(k.cx);
  p.set_cy(k.cy);
  for (double d : k.distortion) p.add_distortion(d);
  return p;
}

Intrinsics FromProto(const v1::Intrinsics& p) {
  Intrinsics k;
  k.width = int(p.width());
  k.height = int(p.height());
  k.fx = p.fx();
  k.fy = p.fy();
  k.cx = p.cx();
  k.cy = p.cy();
  for (int i = 0; i < std::min(5, p.distortion_size()); ++i) k.distortion[size_t(i)] = p.distortion(i);
  return k;
}

v1::Envelope ToProto(const Message& m) {
  v1::Envelope e;
  e.set_message_id(m.message_id);
  e.set_reply_to(m.reply_to);
  std::visit([&e](const auto& payload) { Fill(e, payload); }, m.payload);
  return e;
}

Result<Message> FromProto(const v1::Envelope& e) {
  HAIR_ASSIGN_OR_RETURN(Payload payload, PayloadFromProto(e));
  return Message{e.message_id(), e.reply_to(), std::move(payload)};
}

}  // namespace hair::net
