#include "node/capture_job.h"

#include <fmt/format.h>

#include <chrono>
#include <climits>
#include <future>
#include <optional>
#include <thread>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/geometry/depth.h"
#include "common/sim/sim_world.h"
#include "node/node_clock.h"

namespace hair::node {
namespace {

// Fills the reply as the job goes; Fail() turns it into the reply of a failed capture.
class Reply {
 public:
  Reply(const CaptureJob& job) {
    out_.result.capture_id = job.command.capture_id;
    out_.result.station_id = job.station_id;
    out_.result.depth_unit_m = kSessionDepthUnitM;
  }
  net::CaptureResult& result() { return out_.result; }
  void AddBlob(const std::string& name, const std::string& media_type, std::vector<uint8_t> bytes, int width, int height) {
    net::BlobInfo b;
    b.name = name;
    b.media_type = media_type;
    b.width = uint32_t(width);
    b.height = uint32_t(height);
    b.size_bytes = bytes.size();
    if (name == "depth") b.depth_codec = net::DepthCodec::kHairLossless;
    out_.result.blobs.push_back(std::move(b));
    out_.blobs.emplace_back(bytes.begin(), bytes.end());
  }
  CaptureOutput Fail(const std::string& why) {
    out_.result.ok = false;
    out_.result.error = why;
    return std::move(out_);
  }
  CaptureOutput Done() {
    out_.result.ok = true;
    return std::move(out_);
  }

 private:
  CaptureOutput out_;
};

// In a changing simulated world the frames at T must show the world as it is at T. Reads the
// generation the camera shows a margin before T, then the world and the camera at T: if the
// camera changed just before T, the frames around T may mix two worlds (colour lags depth by up
// to a frame). Waits until T.
Result<sim::SimWorld> WorldAtTrigger(const ChangingWorld& world, int64_t t_node) {
  HAIR_ASSIGN_OR_RETURN(int before, world.shown_generation());
  SleepUntilNodeNs(t_node);
  HAIR_ASSIGN_OR_RETURN(sim::SimWorld now, sim::ReadSimWorld(world.path));
  HAIR_ASSIGN_OR_RETURN(int shown, world.shown_generation());
  if (shown != now.generation || before != shown)
    return FailedPrecondition("the simulated world is at generation " + std::to_string(now.generation) + " but the camera still shows generation " +
                              std::to_string(before) + (before != shown ? " (it changed just before T)" : "") +
                              "; wait a second after moving the board");
  return now;
}

// The still camera fires at T; its still is taken (a real camera's download, or the simulated
// exposure) while the depth frames after T arrive.
std::future<Result<DslrStill>> StillAt(std::shared_ptr<StillCamera> still, int64_t t_node) {
  return std::async(std::launch::async, [still = std::move(still), t_node]() -> Result<DslrStill> {
    SleepUntilNodeNs(t_node);
    return still->Capture();
  });
}

}  // namespace

Status CaptureJobOptions::Validate() const {
  if (frame_period_ns <= 0) return InvalidArgument("capture job: frame_period_ns must be positive");
  if (late_frames_grace_ns <= 0) return InvalidArgument("capture job: late_frames_grace_ns must be positive");
  if (max_trigger_lead_ns <= 0) return InvalidArgument("capture job: max_trigger_lead_ns must be positive");
  return Status::Ok();
}

Status CheckCaptureCommand(const CaptureJobOptions& o, const net::CaptureCommand& command, const int64_t server_now_ns, const size_t ring_capacity) {
  if (command.depth_frames > ring_capacity)
    return InvalidArgument("capture " + command.capture_id + " asks for " + std::to_string(command.depth_frames) +
                           " depth frames; the ring holds " + std::to_string(ring_capacity));
  int64_t lead = 0;
  const int64_t ring_span_ns = int64_t(ring_capacity + 1) * o.frame_period_ns;
  if (__builtin_sub_overflow(command.trigger_server_ns, server_now_ns, &lead) || lead > o.max_trigger_lead_ns || lead < -ring_span_ns)
    return InvalidArgument(fmt::format("capture {}: its trigger lies {:.1f} s from now on the server clock; a trigger may lie up to {:g} s ahead and {:.2f} s back (the ring)",
                                       command.capture_id, (double(command.trigger_server_ns) - double(server_now_ns)) * 1e-9,
                                       o.max_trigger_lead_ns * 1e-9, ring_span_ns * 1e-9));
  return Status::Ok();
}

StillCamera::StillCamera(std::unique_ptr<DslrSource> source, std::string driver)
    : source_(std::move(source)), driver_(std::move(driver)), description_(source_->Describe()) {}

Result<DslrStill> StillCamera::Capture() {
  std::lock_guard<std::mutex> lock(mu_);
  auto s = source_->Capture();
  if (!s.ok()) return s.status().WithContext("DSLR (" + description_ + ")");
  return s;
}

bool ChangingWorld::Settling() const {
  auto w = sim::ReadSimWorld(path);
  if (!w.ok()) return true;
  auto shown = shown_generation();
  if (!shown.ok() || *shown != w->generation) return true;
  return still_ready && !still_ready(w->generation);
}

net::CaptureResult RefusedCapture(const net::CaptureCommand& command, int station_id, const std::string& error) {
  net::CaptureResult r;
  r.capture_id = command.capture_id;
  r.station_id = station_id;
  r.error = error;
  return r;
}

namespace {

// The frames chosen for a capture, oldest first, with their server-clock times and skews.
struct ChosenFrames {
  std::vector<RingFrame> frames;
  std::vector<int64_t> server_ns, skew_ns;
};

// Waits until the ring holds the frame nearest T and the n-1 after it (frames reach the ring a
// little after they are taken), or gives up a grace time after they should have arrived, then
// chooses them. A busy PC drops frames, so it waits for n frames rather than for n periods.
Result<ChosenFrames> WaitForFrames(const CaptureJobOptions& o, const FrameRing& ring, const ClockEstimate& clock, int64_t trigger, int n) {
  const int64_t t_node = clock.ServerToNode(trigger);
  const int64_t from = t_node - o.frame_period_ns / 2;
  const int64_t give_up = t_node + int64_t(n) * o.frame_period_ns + o.late_frames_grace_ns;
  while (NodeClockNs() < give_up && ring.CountSince(from) < size_t(n)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<RingFrame> candidates = ring.Between(t_node - 3 * o.frame_period_ns, INT64_MAX);
  std::vector<int64_t> server_ns;
  for (const auto& f : candidates) server_ns.push_back(clock.NodeToServer(f.node_time_ns));
  auto choice = ChooseFrames(server_ns, trigger, n);
  if (!choice.ok()) {
    auto newest = ring.NewestTimeNs();
    return FailedPrecondition(choice.status().message() + " (ring holds " + std::to_string(ring.size()) + " frames, newest at node " +
                              std::to_string(newest ? *newest * 1e-9 : 0.0) + " s; trigger at node " + std::to_string(t_node * 1e-9) + " s)");
  }
  ChosenFrames c;
  for (size_t k = 0; k < choice->indices.size(); ++k) {
    c.frames.push_back(std::move(candidates[choice->indices[k]]));
    c.server_ns.push_back(server_ns[choice->indices[k]]);
    c.skew_ns.push_back(choice->skew_ns[k]);
  }
  return c;
}

// The chosen frames' stamps, their temporal filter (§3.2.2) with its count, and the Kinect colour
// of the frame nearest T.
Status AddDepth(const ChosenFrames& c, Reply& reply) {
  net::CaptureResult& r = reply.result();
  std::vector<DepthImage> depth;
  for (size_t k = 0; k < c.frames.size(); ++k) {
    depth.push_back(c.frames[k].depth);
    r.frames.push_back({net::DeviceKind::kDepth, c.frames[k].device_timestamp_us, c.server_ns[k], c.skew_ns[k]});
  }
  // The trigger skew: how far the frame nearest T is from T. The frames after it are later by design.
  r.max_skew_ns = c.skew_ns[0];
  TemporalFilterResult filtered = TemporalFilter(depth);
  DepthImage mean = QuantizeDepth(filtered, kSessionDepthUnitM);
  reply.AddBlob("depth", "application/x-hair-depth", EncodeDepthLossless(mean), mean.width, mean.height);
  HAIR_ASSIGN_OR_RETURN(Bytes count_png, EncodeGrayPng(mean.width, mean.height, filtered.count));
  reply.AddBlob("depth_count", "image/png", std::move(count_png), mean.width, mean.height);
  const ColorImage& color = c.frames[0].color;
  if (!color.rgb.empty()) {
    HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeColorPng(color));
    reply.AddBlob("kinect_rgb", "image/png", std::move(png), color.width, color.height);
  }
  return Status::Ok();
}

// The IR image shows the board for the depth camera's own calibration.
Status AddIr(const CaptureDevices& devices, Reply& reply) {
  auto ir = devices.capture_ir ? devices.capture_ir() : Result<IrFrame>(FailedPrecondition("the station takes no IR frames"));
  if (!ir.ok()) return ir.status().WithContext("calibration capture needs an IR frame");
  HAIR_ASSIGN_OR_RETURN(Bytes png, EncodeGrayPng(ir->width, ir->height, ir->gray));
  reply.AddBlob("ir", "image/png", std::move(png), ir->width, ir->height);
  return Status::Ok();
}

}  // namespace

CaptureOutput RunCaptureJob(const CaptureJobOptions& o, const CaptureJob& job, const CaptureDevices& devices) {
  Reply reply(job);
  if (Status s = o.Validate(); !s.ok()) return reply.Fail(s.message());
  const int64_t t_node = job.clock.ServerToNode(job.command.trigger_server_ns);
  std::optional<sim::SimWorld> world;
  if (devices.world) {
    auto w = WorldAtTrigger(*devices.world, t_node);
    if (!w.ok()) return reply.Fail(w.status().message());
    world = *w;
  }
  std::future<Result<DslrStill>> still;
  if (job.command.dslr && devices.still) still = StillAt(devices.still, t_node);
  auto chosen = WaitForFrames(o, *devices.ring, job.clock, job.command.trigger_server_ns, std::max(1, int(job.command.depth_frames)));
  if (!chosen.ok()) return reply.Fail(chosen.status().message());
  if (Status s = AddDepth(*chosen, reply); !s.ok()) return reply.Fail(s.message());
  if (still.valid()) {
    auto s = still.get();
    if (!s.ok()) return reply.Fail(s.status().message());
    reply.AddBlob("dslr", "image/jpeg", std::move(s->jpeg), s->width, s->height);
    for (const auto& [k, v] : s->settings) reply.result().dslr_settings[k] = v;
  }
  if (job.command.kind == net::CaptureKind::kCalibration)
    if (Status s = AddIr(devices, reply); !s.ok()) return reply.Fail(s.message());
  if (world) {
    auto shown = devices.world->shown_generation();
    if (shown.ok() && *shown != world->generation) return reply.Fail("the simulated world changed during the capture; capture again");
  }
  return reply.Done();
}

}  // namespace hair::node
