#include "node/capture_job.h"

#include <chrono>
#include <climits>
#include <future>
#include <optional>
#include <thread>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/geometry/depth.h"
#include "common/sim/sim_world.h"

namespace hair::node {
namespace {

void SleepUntilNodeNs(int64_t node_ns) { std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(node_ns))); }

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

CaptureOutput RunCaptureJob(const CaptureJobOptions& o, const CaptureJob& job, const CaptureDevices& devices) {
  Reply reply(job);
  if (Status s = o.Validate(); !s.ok()) return reply.Fail(s.message());
  const int n = std::max(1, int(job.command.depth_frames));
  const int64_t trigger = job.command.trigger_server_ns;
  const int64_t t_node = job.clock.ServerToNode(trigger);
  std::optional<sim::SimWorld> world;
  if (devices.world) {
    auto w = WorldAtTrigger(*devices.world, t_node);
    if (!w.ok()) return reply.Fail(w.status().message());
    world = *w;
  }
  std::future<Result<DslrStill>> still;
  if (job.command.dslr && devices.still) still = StillAt(devices.still, t_node);
  // Wait until the ring holds the frame nearest T and the n-1 after it (frames reach the ring a
  // little after they are taken), or give up a grace time after they should have arrived.
  // A busy PC drops frames, so wait for n frames rather than for n periods.
  const FrameRing& ring = *devices.ring;
  const int64_t from = t_node - o.frame_period_ns / 2;
  const int64_t give_up = t_node + int64_t(n) * o.frame_period_ns + o.late_frames_grace_ns;
  while (MonotonicNs() < give_up && ring.CountSince(from) < size_t(n)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<RingFrame> frames = ring.Between(t_node - 3 * o.frame_period_ns, INT64_MAX);
  std::vector<int64_t> server_times;
  for (const auto& f : frames) server_times.push_back(job.clock.NodeToServer(f.node_time_ns));
  auto choice = ChooseFrames(server_times, trigger, n);
  if (!choice.ok()) {
    auto newest = ring.NewestTimeNs();
    return reply.Fail(choice.status().message() + " (ring holds " + std::to_string(ring.size()) + " frames, newest at node " +
                      std::to_string(newest ? *newest * 1e-9 : 0.0) + " s; trigger at node " + std::to_string(t_node * 1e-9) + " s)");
  }
  std::vector<DepthImage> depth;
  net::CaptureResult& r = reply.result();
  for (size_t k = 0; k < choice->indices.size(); ++k) {
    const RingFrame& f = frames[choice->indices[k]];
    depth.push_back(f.depth);
    r.frames.push_back({net::DeviceKind::kDepth, f.device_timestamp_us, server_times[choice->indices[k]], choice->skew_ns[k]});
  }
  // The trigger skew: how far the frame nearest T is from T. The frames after it are later by design.
  r.max_skew_ns = choice->skew_ns[0];
  TemporalFilterResult filtered = TemporalFilter(depth);
  DepthImage mean = QuantizeDepth(filtered, kSessionDepthUnitM);
  reply.AddBlob("depth", "application/x-hair-depth", EncodeDepthLossless(mean), mean.width, mean.height);
  auto count_png = EncodeGrayPng(mean.width, mean.height, filtered.count);
  if (!count_png.ok()) return reply.Fail(count_png.status().message());
  reply.AddBlob("depth_count", "image/png", std::move(*count_png), mean.width, mean.height);
  const RingFrame& first = frames[choice->indices[0]];
  if (!first.color.rgb.empty()) {
    auto png = EncodeColorPng(first.color);
    if (!png.ok()) return reply.Fail(png.status().message());
    reply.AddBlob("kinect_rgb", "image/png", std::move(*png), first.color.width, first.color.height);
  }
  if (still.valid()) {
    auto s = still.get();
    if (!s.ok()) return reply.Fail(s.status().message());
    reply.AddBlob("dslr", "image/jpeg", std::move(s->jpeg), s->width, s->height);
    for (const auto& [k, v] : s->settings) r.dslr_settings[k] = v;
  }
  if (job.command.kind == net::CaptureKind::kCalibration) {
    // The IR image shows the board for the depth camera's own calibration.
    auto ir = devices.capture_ir ? devices.capture_ir() : Result<IrFrame>(FailedPrecondition("the station takes no IR frames"));
    if (!ir.ok()) return reply.Fail("calibration capture needs an IR frame: " + ir.status().message());
    auto png = EncodeGrayPng(ir->width, ir->height, ir->gray);
    if (!png.ok()) return reply.Fail(png.status().message());
    reply.AddBlob("ir", "image/png", std::move(*png), ir->width, ir->height);
  }
  if (world) {
    auto shown = devices.world->shown_generation();
    if (shown.ok() && *shown != world->generation) return reply.Fail("the simulated world changed during the capture; capture again");
  }
  return reply.Done();
}

}  // namespace hair::node
