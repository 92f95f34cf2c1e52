#include "node/frame_ring.h"

#include <algorithm>
#include <cstdlib>

namespace hair::node {

FrameRing::FrameRing(size_t capacity) : capacity_(std::max<size_t>(1, capacity)) {}

RingFrame FrameRing::Push(RingFrame frame) {
  std::lock_guard<std::mutex> lock(mu_);
  frames_.push_back(std::move(frame));
  RingFrame oldest;
  while (frames_.size() > capacity_) {
    oldest = std::move(frames_.front());
    frames_.pop_front();
  }
  ++pushed_;
  return oldest;
}

size_t FrameRing::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return frames_.size();
}

uint64_t FrameRing::pushed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pushed_;
}

std::vector<RingFrame> FrameRing::Between(int64_t from_ns, int64_t to_ns) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<RingFrame> out;
  for (const auto& f : frames_)
    if (f.node_time_ns >= from_ns && f.node_time_ns <= to_ns) out.push_back(f);
  return out;
}

size_t FrameRing::CountSince(int64_t from_ns) const {
  std::lock_guard<std::mutex> lock(mu_);
  return size_t(std::count_if(frames_.begin(), frames_.end(), [&](const RingFrame& f) { return f.node_time_ns >= from_ns; }));
}

std::optional<int64_t> FrameRing::NewestTimeNs() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (frames_.empty()) return std::nullopt;
  return frames_.back().node_time_ns;
}

size_t FrameRing::Restamp(int64_t offset_ns) {
  std::lock_guard<std::mutex> lock(mu_);
  size_t moved = 0;
  for (auto& f : frames_) {
    const int64_t t = int64_t(f.device_timestamp_us) * 1000 + offset_ns;
    moved += t != f.node_time_ns;
    f.node_time_ns = t;
  }
  return moved;
}

size_t StampAndPush(DeviceClockMapper& mapper, FrameRing& ring, RingFrame frame, int64_t host_ns, RingFrame* let_go) {
  const int64_t before = mapper.offset_ns();
  const bool first = ring.pushed() == 0;
  frame.node_time_ns = mapper.Map(frame.device_timestamp_us, host_ns);
  size_t moved = 0;
  if (!first && std::llabs(mapper.offset_ns() - before) > mapper.step_ns()) moved = ring.Restamp(mapper.offset_ns());
  RingFrame oldest = ring.Push(std::move(frame));
  if (let_go) *let_go = std::move(oldest);
  return moved;
}

Result<FrameChoice> ChooseFrames(const std::vector<int64_t>& t, int64_t trigger_ns, int n) {
  if (n < 1) return InvalidArgument("frames to average must be at least 1");
  if (t.empty()) return FailedPrecondition("no frames in the ring buffer around the trigger time");
  size_t best = 0;
  for (size_t i = 1; i < t.size(); ++i)
    if (std::llabs(t[i] - trigger_ns) < std::llabs(t[best] - trigger_ns)) best = i;
  if (best + size_t(n) > t.size())
    return FailedPrecondition("only " + std::to_string(t.size() - best) + " frames from the one nearest the trigger; " + std::to_string(n) +
                              " are needed (is the ring buffer too short, or the trigger too late?)");
  FrameChoice c;
  for (size_t i = best; i < best + size_t(n); ++i) {
    c.indices.push_back(i);
    c.skew_ns.push_back(std::llabs(t[i] - trigger_ns));
  }
  return c;
}

int64_t DeviceClockMapper::Map(uint64_t device_us, int64_t host_ns) {
  const int64_t gap = host_ns - int64_t(device_us) * 1000;
  if (!gaps_.empty() && gap - *std::min_element(gaps_.begin(), gaps_.end()) > step_ns_) {
    if (++late_in_a_row_ >= step_frames_) {
      gaps_.erase(gaps_.begin(), gaps_.end() - std::ptrdiff_t(std::min(gaps_.size(), step_frames_ - 1)));
      late_in_a_row_ = 0;
      ++steps_;
    }
  } else {
    late_in_a_row_ = 0;
  }
  gaps_.push_back(gap);
  while (gaps_.size() > window_) gaps_.pop_front();
  offset_ns_ = *std::min_element(gaps_.begin(), gaps_.end());
  return int64_t(device_us) * 1000 + offset_ns_;
}

}  // namespace hair::node
