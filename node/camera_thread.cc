#include "node/camera_thread.h"

#include <pthread.h>
#include <sched.h>
#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <cstring>

#include "node/node_clock.h"

namespace hair::node {

Status CameraThreadOptions::Validate() const {
  if (station_id < 1 || station_id > 64) return InvalidArgument("camera thread: station id must be 1..64, got " + std::to_string(station_id));
  if (ring_frames < 8) return InvalidArgument("camera thread: ring_frames must be at least 8, got " + std::to_string(ring_frames));
  if (read_timeout_ms <= 0) return InvalidArgument("camera thread: read_timeout_ms must be positive");
  if (realtime_priority < 0 || realtime_priority > 99) return InvalidArgument("camera thread: realtime_priority must be 0..99");
  return Status::Ok();
}

CameraThread::CameraThread(const CameraThreadOptions& options, std::unique_ptr<OpenNiCamera> camera)
    : options_(options), camera_(std::move(camera)), ring_(size_t(options.ring_frames)) {
  HAIR_CHECK(camera_ != nullptr);
}

CameraThread::~CameraThread() { Stop(); }

Status CameraThread::Start() {
  HAIR_RETURN_IF_ERROR(options_.Validate());
  if (thread_.joinable()) return FailedPrecondition("camera thread: already started");
  if (!options_.record_path.empty()) {
    HAIR_RETURN_IF_ERROR(camera_->StartRecording(options_.record_path));
    recording_ = true;
    spdlog::info("station {}: recording to {}", options_.station_id, options_.record_path);
  }
  stop_ = false;
  thread_ = std::thread([this] { Loop(); });
  return Status::Ok();
}

void CameraThread::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (recording_) {
    camera_->StopRecording();
    recording_ = false;
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& r : ir_requests_) r->set_value(Status(StatusCode::kUnavailable, "the camera thread stopped before it took the IR frame"));
  ir_requests_.clear();
}

CameraStatus CameraThread::status() const {
  CameraStatus s;
  s.fps = camera_->fps();
  s.buffer_fill = ring_.size();
  s.buffer_capacity = ring_.capacity();
  s.frames_dropped = dropped_;
  std::lock_guard<std::mutex> lock(mu_);
  s.last_error = last_error_;
  return s;
}

Result<IrFrame> CameraThread::CaptureIr(std::chrono::milliseconds timeout) {
  auto p = std::make_shared<std::promise<Result<IrFrame>>>();
  auto f = p->get_future();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!thread_.joinable() || stop_) return Status(StatusCode::kUnavailable, "the camera thread is not running");
    ir_requests_.push_back(p);
  }
  if (f.wait_for(timeout) != std::future_status::ready)
    return Status(StatusCode::kUnavailable, fmt::format("the camera thread took no IR frame within {:g} s", timeout.count() * 1e-3));
  return f.get();
}

Result<int> CameraThread::IntProperty(int id, std::chrono::milliseconds timeout) {
  auto p = std::make_shared<std::promise<Result<int>>>();
  auto f = p->get_future();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!thread_.joinable() || stop_) return Status(StatusCode::kUnavailable, "the camera thread is not running");
    property_requests_.emplace_back(id, p);
  }
  if (f.wait_for(timeout) != std::future_status::ready)
    return Status(StatusCode::kUnavailable, fmt::format("the camera thread read no device property within {:g} s", timeout.count() * 1e-3));
  return f.get();
}

void CameraThread::ServePropertyRequests() {
  std::deque<std::pair<int, std::shared_ptr<std::promise<Result<int>>>>> requests;
  {
    std::lock_guard<std::mutex> lock(mu_);
    requests.swap(property_requests_);
  }
  for (auto& [id, promise] : requests) promise->set_value(camera_->IntProperty(id));
}

void CameraThread::ServeIrRequest(int* last_index) {
  std::shared_ptr<std::promise<Result<IrFrame>>> request;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (ir_requests_.empty()) return;
    request = ir_requests_.front();
    ir_requests_.pop_front();
  }
  IrFrame shot;
  auto gray = camera_->CaptureIr(&shot.width, &shot.height);
  if (gray.ok()) {
    shot.gray = std::move(*gray);
    request->set_value(std::move(shot));
  } else {
    request->set_value(gray.status());
  }
  *last_index = -1;  // the colour stream restarted; do not count the gap as drops
}

void CameraThread::Loop() {
  // Frames the camera thread does not read within a frame period are lost (OpenNI2 keeps the
  // newest frame of a stream), so it runs at real-time priority where the node may.
  if (options_.realtime_priority > 0) {
    sched_param sp{};
    sp.sched_priority = options_.realtime_priority;
    if (int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      spdlog::warn("station {}: camera thread at normal priority ({}); frames may drop on a busy PC. Grant CAP_SYS_NICE (the systemd unit does)",
                   options_.station_id, std::strerror(rc));
  }
  DeviceClockMapper mapper;
  int last_index = -1;
  ColorFrame color;
  DepthFrame d;
  // Once the ring is full, each frame is read into the buffers of the one it lets go of: no
  // allocation in this loop (a fresh 1.5 MB a frame is also a page fault per page touched).
  RingFrame spare;
  while (!stop_) {
    ServeIrRequest(&last_index);
    ServePropertyRequests();
    d.depth = std::move(spare.depth);
    if (Status read = camera_->ReadDepthKeepingColor(&d, &color, options_.read_timeout_ms); !read.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      last_error_ = read.message();
      continue;
    }
    if (last_index >= 0 && d.frame_index > last_index + 1) {
      dropped_ += uint64_t(d.frame_index - last_index - 1);
      spdlog::warn("station {}: {} depth frame(s) dropped before frame {} ({} in all)", options_.station_id, d.frame_index - last_index - 1,
                   d.frame_index, dropped_.load());
    }
    last_index = d.frame_index;
    RingFrame f;
    f.device_timestamp_us = d.device_timestamp_us;
    f.depth = std::move(d.depth);
    f.color = std::move(spare.color);
    f.color = color.color;  // a copy into the reused buffer
    const int mapper_steps = mapper.steps();
    if (size_t moved = StampAndPush(mapper, ring_, std::move(f), NodeClockFromMonotonicNs(d.host_monotonic_ns), &spare); moved > 0)
      spdlog::warn("station {}: the node clock stepped {} the device clock at frame {}; the {} frames in the ring are re-stamped on it",
                   options_.station_id, mapper.steps() != mapper_steps ? "ahead of" : "back against", d.frame_index, moved);
  }
}

}  // namespace hair::node
