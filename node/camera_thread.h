// The station's camera thread: reads depth and colour from the OpenNI2 camera into the frame ring
// (DESIGN §1), counts dropped frames, and takes IR frames between depth frames when asked.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/core/status.h"
#include "node/devices/openni2_camera.h"
#include "node/frame_ring.h"

namespace hair::node {

struct CameraThreadOptions {
  // 1-based station number, for log lines.
  int station_id = 1;
  // Frames kept in the ring buffer (90 = 3 s at 30 fps), at least 8.
  int ring_frames = 90;
  // Also record the camera's streams to this .oni file (openni::Recorder); empty for none.
  std::string record_path;
  // How long one read waits for the next depth frame before it counts as an error, ms (> 0).
  int read_timeout_ms = 1000;
  // SCHED_FIFO priority of the thread where the node may (1..99); 0 keeps normal priority.
  int realtime_priority = 10;
  Status Validate() const;
};

// What the camera thread reports for heartbeats.
struct CameraStatus {
  double fps = 0;
  size_t buffer_fill = 0, buffer_capacity = 0;
  uint64_t frames_dropped = 0;
  // The last read error, empty while there has been none.
  std::string last_error;
};

// Owns the camera and its thread. Stop(), or the destructor, stops and joins the thread, so
// every way out of the code that made it leaves no thread running.
class CameraThread {
 public:
  CameraThread(const CameraThreadOptions& options, std::unique_ptr<OpenNiCamera> camera);
  ~CameraThread();
  CameraThread(const CameraThread&) = delete;
  CameraThread& operator=(const CameraThread&) = delete;

  // Starts the recording (when asked for) and the thread.
  Status Start();
  // Stops and joins the thread and ends the recording. Safe to call twice.
  void Stop();

  OpenNiCamera& camera() { return *camera_; }
  const FrameRing& ring() const { return ring_; }
  CameraStatus status() const;
  // Asks the thread for one IR frame and waits for it up to timeout.
  Result<IrFrame> CaptureIr(std::chrono::milliseconds timeout);
  // Reads an integer device property on the camera thread (between two frames) and waits for it up
  // to timeout. OpenNI2 is not safe to call on one device from two threads: a property read from a
  // capture job while the camera thread waited on the streams crashed inside libOpenNI2.
  Result<int> IntProperty(int id, std::chrono::milliseconds timeout);

 private:
  void Loop();
  void ServeIrRequest(int* last_index);
  void ServePropertyRequests();

  CameraThreadOptions options_;
  std::unique_ptr<OpenNiCamera> camera_;
  FrameRing ring_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;  // guards last_error_, ir_requests_ and property_requests_
  std::string last_error_;
  std::deque<std::shared_ptr<std::promise<Result<IrFrame>>>> ir_requests_;
  std::deque<std::pair<int, std::shared_ptr<std::promise<Result<int>>>>> property_requests_;
  bool recording_ = false;
  std::thread thread_;
};

}  // namespace hair::node
