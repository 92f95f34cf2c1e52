// The node's ring buffer of recent frames (DESIGN §1) and the choice of the frames for a capture:
// the one nearest the trigger time T on the server clock, and the N-1 after it (§3.2.2).
#pragma once

#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::node {

struct RingFrame {
  DepthImage depth;
  ColorImage color;  // may be empty
  uint64_t device_timestamp_us = 0;
  int64_t node_time_ns = 0;  // the device timestamp mapped onto the node's monotonic clock
};

// One 8-bit IR frame, taken between depth frames for a calibration capture.
struct IrFrame {
  std::vector<uint8_t> gray;
  int width = 0, height = 0;
};

// Thread-safe: the camera thread pushes, the capture handler selects.
class FrameRing {
 public:
  explicit FrameRing(size_t capacity);
  // Adds a frame; the oldest one the ring lets go of comes back (empty if none), so that the
  // camera thread can read the next frame into its buffers.
  RingFrame Push(RingFrame frame);
  size_t size() const;
  size_t capacity() const { return capacity_; }
  // Frames with node_time_ns in [from_ns, to_ns], oldest first.
  std::vector<RingFrame> Between(int64_t from_ns, int64_t to_ns) const;
  // How many frames have node_time_ns >= from_ns (no copies).
  size_t CountSince(int64_t from_ns) const;
  std::optional<int64_t> NewestTimeNs() const;
  uint64_t pushed() const;
  // Puts every frame's node_time_ns at its device timestamp plus offset_ns (the device-to-node
  // offset after the node clock stepped); returns how many frames it moved.
  size_t Restamp(int64_t offset_ns);

 private:
  size_t capacity_;
  mutable std::mutex mu_;
  std::deque<RingFrame> frames_;
  uint64_t pushed_ = 0;
};

struct FrameChoice {
  std::vector<size_t> indices;   // into the candidates, oldest first
  std::vector<int64_t> skew_ns;  // |t - T| of each chosen frame
};
// From time-ordered candidate times (already on the server clock), the frame nearest T and the
// n-1 frames after it. Fails when fewer than n frames follow the nearest one.
Result<FrameChoice> ChooseFrames(const std::vector<int64_t>& server_times_ns, int64_t trigger_ns, int n);

// Maps device timestamps (microseconds, arbitrary origin) onto the node's monotonic clock. A frame
// is read some time after it was taken, never before, so the smallest host-minus-device gap seen
// in a sliding window is the best estimate of the offset. A host clock that steps back lowers the
// gap at once; one that steps ahead raises every gap, and when the last step_frames gaps all
// exceed the window's smallest by more than step_ns the window restarts from them (a stalled
// reader that made them late lowers it again with its next timely frame).
class DeviceClockMapper {
 public:
  explicit DeviceClockMapper(size_t window = 90, size_t step_frames = 10, int64_t step_ns = 50'000'000)
      : window_(window), step_frames_(step_frames), step_ns_(step_ns) {}
  // Feeds one frame's device stamp and the host time it was read; returns its host time.
  int64_t Map(uint64_t device_us, int64_t host_ns);
  // The device-to-host offset the last Map used (host ns = device us x 1000 + offset).
  int64_t offset_ns() const { return offset_ns_; }
  int64_t step_ns() const { return step_ns_; }
  // Restarts of the window for a host clock that stepped ahead.
  int steps() const { return steps_; }

 private:
  size_t window_, step_frames_;
  int64_t step_ns_;
  std::deque<int64_t> gaps_;
  size_t late_in_a_row_ = 0;
  int steps_ = 0;
  int64_t offset_ns_ = 0;
};

// Stamps a frame read at host_ns (the node clock) through the mapper and pushes it. When the
// mapper's offset moved by more than its step threshold (the node clock stepped, back at once or
// ahead after its step frames), the frames already in the ring are re-stamped on the new offset
// first, so that a capture never takes a frame from before the step for one after it. Returns
// how many frames were re-stamped (0 on no step). The frame the ring lets go of goes to *let_go.
size_t StampAndPush(DeviceClockMapper& mapper, FrameRing& ring, RingFrame frame, int64_t host_ns, RingFrame* let_go = nullptr);

}  // namespace hair::node
