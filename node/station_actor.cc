#include "node/station_actor.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <variant>

#include "common/codec/image_codec.h"
#include "common/sim/rig.h"
#include "node/node_clock.h"

namespace hair::node {
namespace {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

constexpr int64_t kMsNs = 1'000'000;

}  // namespace

net::Hello MakeHello(int station_id, const std::string& hostname, const StationDeviceInfo& d) {
  net::Hello h;
  h.station_id = station_id;
  h.hostname = hostname;
  h.software_version = HAIR_VERSION;
  auto add = [&](net::DeviceKind kind, const std::string& driver, const Intrinsics& k, const std::string& model) {
    h.devices.push_back({kind, driver, d.camera_uri, d.camera_serial, model, k});
  };
  if (d.sim_factory) {
    const StationDeviceInfo::Factory& f = *d.sim_factory;
    add(net::DeviceKind::kDepth, "openni2", f.depth, "simulated Kinect v1 depth");
    add(net::DeviceKind::kKinectRgb, "openni2", f.rgb, "simulated Kinect v1 RGB (not registered)");
    if (d.dslr_driver == "sim") add(net::DeviceKind::kDslr, "sim", f.dslr, d.dslr_description);
    add(net::DeviceKind::kIr, "openni2", f.ir, "simulated Kinect v1 IR");
  } else {
    add(net::DeviceKind::kDepth, "openni2", sim::NominalIrIntrinsics(), d.camera_name);
    add(net::DeviceKind::kKinectRgb, "openni2", sim::NominalRgbIntrinsics(), d.camera_name);
  }
  if (!d.dslr_driver.empty() && d.dslr_driver != "sim")
    h.devices.push_back({net::DeviceKind::kDslr, d.dslr_driver, "", "", d.dslr_description, sim::NominalDslrIntrinsics()});
  return h;
}

net::Heartbeat MakeHeartbeat(const HeartbeatInputs& in) {
  net::Heartbeat b;
  b.station_id = in.station_id;
  b.state = in.capturing ? net::StationState::kCapturing : in.settling ? net::StationState::kStarting : net::StationState::kStreaming;
  b.fps = in.camera.fps;
  b.buffer_fill = uint32_t(in.camera.buffer_fill);
  b.buffer_capacity = uint32_t(in.camera.buffer_capacity);
  b.frames_dropped = in.camera.frames_dropped;
  b.last_error = in.camera.last_error;
  b.usb_events = in.usb_events;
  b.clock_offset_ms = in.clock.offset_ns * 1e-6;
  b.clock_drift_ppm = in.clock.drift * 1e6;
  b.clock_round_trip_ms = in.clock.min_round_trip_ns * 1e-6;
  return b;
}

ColorImage ColorPreview(const ColorImage& c, int width_px) {
  const int k = std::max(1, c.width / std::max(1, width_px));
  ColorImage p(c.width / k, c.height / k);
  for (int v = 0; v < p.height; ++v)
    for (int u = 0; u < p.width; ++u)
      for (int ch = 0; ch < 3; ++ch) p.rgb[(size_t(v) * p.width + u) * 3 + ch] = c.rgb[(size_t(v * k) * c.width + u * k) * 3 + ch];
  return p;
}

ColorImage DepthPreview(const DepthImage& d, int width_px) {
  const int k = std::max(1, d.width / std::max(1, width_px));
  ColorImage p(d.width / k, d.height / k);
  uint16_t lo = 0xffff, hi = 0;
  for (uint16_t z : d.data)
    if (z) lo = std::min(lo, z), hi = std::max(hi, z);
  for (int v = 0; v < p.height; ++v)
    for (int u = 0; u < p.width; ++u) {
      const uint16_t z = d.at(u * k, v * k);
      if (!z) continue;
      const double t = hi > lo ? double(hi - z) / double(hi - lo) : 1.0;  // 1 near, 0 far
      uint8_t* px = &p.rgb[(size_t(v) * p.width + u) * 3];
      px[0] = uint8_t(60 + 195 * t);
      px[1] = uint8_t(40 + 160 * t * t);
      px[2] = uint8_t(120 * (1 - t));
    }
  return p;
}

Status StationActorOptions::Validate() const {
  if (station_id < 1 || station_id > 64) return InvalidArgument("station id must be 1..64, got " + std::to_string(station_id));
  if (heartbeat_ms < 50 || clock_ping_ms < 20) return InvalidArgument("heartbeat_ms must be >= 50 and clock_ping_ms >= 20");
  if (first_pings < 0 || first_ping_ms < 20) return InvalidArgument("first_pings must be >= 0 and first_ping_ms >= 20");
  if (hello_ms < 20 || duplicate_retry_ms < hello_ms) return InvalidArgument("hello_ms must be >= 20 and duplicate_retry_ms >= hello_ms");
  if (poll_ms <= 0) return InvalidArgument("poll_ms must be positive");
  if (preview_ms != 0 && preview_ms < 100) return InvalidArgument("preview_ms must be 0 (no previews) or 100 or more");
  if (preview_width_px < 16 || preview_width_px > 640) return InvalidArgument("preview_width_px must be 16..640");
  return capture.Validate();
}

StationActor::StationActor(const StationActorOptions& options, StationParts parts, zmq::socket_t socket)
    : options_(options), parts_(std::move(parts)), socket_(std::move(socket)) {
  HAIR_CHECK(options_.Validate().ok());
  HAIR_CHECK(parts_.ring != nullptr && parts_.camera_status);
}

StationActor::~StationActor() {
  for (auto& j : jobs_) j.output.wait();
}

Status StationActor::Run(const std::atomic<bool>& stop) {
  while (!stop && !refused_) Turn();
  for (auto& j : jobs_) j.output.wait();
  return refused_.value_or(Status::Ok());
}

void StationActor::Turn() {
  SendDue(NodeClockNs());
  SendFinishedJobs();
  zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
  net::PollOrInterrupted(items, 1, std::chrono::milliseconds(options_.poll_ms));
  if (!(items[0].revents & ZMQ_POLLIN)) return;
  auto received = net::Receive(socket_, false, options_.limits);
  if (auto* err = std::get_if<net::WireError>(&received)) {
    spdlog::warn("station {}: dropped a message from the server: {}", options_.station_id, err->status.ToString());
    return;
  }
  OnMessage(std::get<net::WireMessage>(received).message);
}

void StationActor::OnMessage(const net::Message& m) {
  std::visit(
      Overloaded{
          [&](const net::Welcome& w) { OnWelcome(w); },
          [&](const net::Reject& r) { OnReject(r, m.reply_to); },
          [&](const net::ClockPong& p) { OnClockPong(p, NodeClockNs()); },
          [&](const net::CaptureCommand& c) { OnCaptureCommand(c, m.message_id); },
          [&](const auto&) { spdlog::warn("station {}: ignoring an unexpected {} message", options_.station_id, net::PayloadName(m.payload)); },
      },
      m.payload);
}

void StationActor::OnWelcome(const net::Welcome& welcome) {
  if (!welcomed_) spdlog::info("station {}: welcomed by server {}", options_.station_id, welcome.server_version);
  welcomed_ = true;
}

void StationActor::OnReject(const net::Reject& reject, uint64_t reply_to) {
  // A refusal of a message sent before the last hello (queued while the link was down, or sent
  // while the hello was on its way) says nothing about that hello: saying hello again for each
  // would start over every time, while the server welcomes each of those hellos in turn.
  if (reply_to != 0 && reply_to < hello_id_ && reject.reason != net::RejectReason::kVersionMismatch) {
    spdlog::debug("station {}: server refused message {}, sent before hello {}: {}", options_.station_id, reply_to, hello_id_, reject.message);
    return;
  }
  switch (reject.reason) {
    case net::RejectReason::kDuplicateStation:
      // Another node holds this number, or this node's previous run has not timed out yet.
      spdlog::error("station {}: {}; trying again", options_.station_id, reject.message);
      last_hello_ = NodeClockNs() + int64_t(options_.duplicate_retry_ms - options_.hello_ms) * kMsNs;
      return;
    case net::RejectReason::kVersionMismatch:
      refused_ = FailedPrecondition("the server refused station " + std::to_string(options_.station_id) + ": " + reject.message);
      spdlog::error("station {}: {}", options_.station_id, refused_->message());
      return;
    default:
      spdlog::warn("station {}: server says: {}; saying hello again", options_.station_id, reject.message);
      welcomed_ = false;
      last_hello_ = 0;
  }
}

void StationActor::OnClockPong(const net::ClockPong& pong, int64_t t4_node_ns) {
  ClockSample s{pong.t1_node_ns, pong.t2_server_ns, pong.t3_server_ns, t4_node_ns};
  const int steps = clock_.estimate().steps;
  if (Status st = clock_.AddSample(s); !st.ok()) return spdlog::warn("station {}: clock sample refused: {}", options_.station_id, st.message());
  if (clock_.estimate().steps != steps)
    spdlog::warn("station {}: the node clock stepped by {:+.3f} ms against the server's; the clock sync restarted: {}", options_.station_id,
                 -clock_.estimate().last_step_ns * 1e-6, clock_.estimate().BriefReport());
}

void StationActor::OnCaptureCommand(const net::CaptureCommand& command, uint64_t message_id) {
  // The server sends a capture again when this node comes back on a new connection (its first
  // command, or the result, may have been lost with the old one). A repeat is answered with the
  // same output, never with a second job: a later still would not be the one taken at T.
  for (Job& j : jobs_)
    if (j.capture_id == command.capture_id) {
      spdlog::info("station {}: capture {} asked again while it runs; its result answers both", options_.station_id, command.capture_id);
      j.repeats.push_back(message_id);
      return;
    }
  for (const CaptureOutput& out : kept_)
    if (out.result.capture_id == command.capture_id) {
      spdlog::info("station {}: capture {} asked again; its result sent again", options_.station_id, command.capture_id);
      SendOutput(out, message_id);
      return;
    }
  if (!clock_.estimate().valid) {
    Send(RefusedCapture(command, options_.station_id, "no clock estimate yet"), message_id);
    return;
  }
  if (Status s = CheckCaptureCommand(options_.capture, command, clock_.estimate().NodeToServer(NodeClockNs()), parts_.ring->capacity()); !s.ok()) {
    spdlog::warn("station {}: {}", options_.station_id, s.message());
    Send(RefusedCapture(command, options_.station_id, s.message()), message_id);
    return;
  }
  spdlog::info("station {}: capture {} at T = {:.3f} s (server clock), {} frames", options_.station_id, command.capture_id,
               command.trigger_server_ns * 1e-9, command.depth_frames);
  CaptureJob job{command, options_.station_id, clock_.estimate()};
  CaptureDevices devices{parts_.ring, parts_.still, parts_.capture_ir, parts_.world ? &*parts_.world : nullptr};
  jobs_.push_back({message_id, command.capture_id, {}, std::async(std::launch::async, RunCaptureJob, options_.capture, job, devices)});
}

void StationActor::SendDue(int64_t now) {
  if (!welcomed_ && now - last_hello_ > int64_t(options_.hello_ms) * kMsNs) {
    hello_id_ = next_id_;
    Send(parts_.hello);
    last_hello_ = now;
  }
  // A node clock that stepped back leaves the last ping, beat or preview in the future: due at once.
  auto due = [now](int64_t last, int interval_ms) { return now < last || now - last > int64_t(interval_ms) * kMsNs; };
  const int ping_ms = pings_sent_ < options_.first_pings ? options_.first_ping_ms : options_.clock_ping_ms;
  if (welcomed_ && due(last_ping_, ping_ms)) {
    Send(net::ClockPing{options_.station_id, ++ping_seq_, NodeClockNs()});
    last_ping_ = now;
    ++pings_sent_;
  }
  if (welcomed_ && due(last_beat_, options_.heartbeat_ms)) {
    HeartbeatInputs in;
    in.station_id = options_.station_id;
    in.capturing = !jobs_.empty();
    in.settling = !in.capturing && parts_.world && parts_.world->Settling();
    in.camera = parts_.camera_status();
    in.clock = clock_.estimate();
    if (parts_.take_usb_events) in.usb_events = parts_.take_usb_events();
    Send(MakeHeartbeat(in));
    last_beat_ = now;
  }
  if (welcomed_ && options_.preview_ms > 0 && jobs_.empty() && due(last_preview_, options_.preview_ms)) {
    SendPreviews();
    last_preview_ = now;
  }
}

void StationActor::SendPreviews() {
  const auto newest = parts_.ring->NewestTimeNs();
  if (!newest) return;
  const auto frames = parts_.ring->Between(*newest, *newest);
  if (frames.empty()) return;
  const RingFrame& f = frames.back();
  auto send = [&](net::DeviceKind kind, const ColorImage& img) {
    auto jpeg = EncodeColorJpeg(img, 80);
    if (!jpeg.ok()) return spdlog::debug("station {}: preview not encoded: {}", options_.station_id, jpeg.status().ToString());
    const std::string_view bytes(reinterpret_cast<const char*>(jpeg->data()), jpeg->size());
    Send(net::Preview{options_.station_id, kind, uint32_t(img.width), uint32_t(img.height), 0}, 0, {bytes});
  };
  if (f.depth.width > 0) send(net::DeviceKind::kDepth, DepthPreview(f.depth, options_.preview_width_px));
  if (f.color.width > 0) send(net::DeviceKind::kKinectRgb, ColorPreview(f.color, options_.preview_width_px));
}

void StationActor::SendFinishedJobs() {
  while (!jobs_.empty() && jobs_.front().output.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    CaptureOutput out = jobs_.front().output.get();
    const uint64_t reply_to = jobs_.front().reply_to;
    const std::vector<uint64_t> repeats = std::move(jobs_.front().repeats);
    jobs_.pop_front();
    const net::CaptureResult& r = out.result;
    spdlog::info("station {}: capture {} {} ({} blobs, max skew {:.1f} ms)", options_.station_id, r.capture_id, r.ok ? "done" : "failed: " + r.error,
                 out.blobs.size(), r.max_skew_ns * 1e-6);
    SendOutput(out, reply_to);
    for (uint64_t again : repeats) SendOutput(out, again);
    kept_.push_back(std::move(out));
    if (kept_.size() > kKeptOutputs) kept_.pop_front();
  }
}

void StationActor::SendOutput(const CaptureOutput& out, uint64_t reply_to) {
  std::vector<std::string_view> views(out.blobs.begin(), out.blobs.end());
  Send(out.result, reply_to, views);
}

void StationActor::Send(net::Payload payload, uint64_t reply_to, const std::vector<std::string_view>& blobs) {
  net::Message m{next_id_++, reply_to, std::move(payload)};
  if (Status s = net::Send(socket_, "", m, blobs); !s.ok()) spdlog::warn("station {}: {}", options_.station_id, s.ToString());
}

}  // namespace hair::node
