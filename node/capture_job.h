// One capture at a station (DESIGN §1, §4): the depth frames nearest the trigger time T and the
// ones after it, their temporal filter (§3.2.2), the still at T, and the reply to the server.
// A job runs on its own thread, off the station actor's; it takes plain inputs and returns the
// plain CaptureResult with its blobs. Every failure is data in the result (ok = false, error).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/clock_sync.h"
#include "common/net/messages.h"
#include "node/devices/dslr_source.h"
#include "node/frame_ring.h"

namespace hair::node {

struct CaptureJobOptions {
  // The camera's frame period, ns (30 fps; hair-node sets it from the depth stream's frame rate).
  int64_t frame_period_ns = 33'333'333;
  // How long past the last frame's due time the job waits for it to reach the ring, ns (> 0).
  int64_t late_frames_grace_ns = 2'000'000'000;
  // How far ahead of the node's reading of the server clock a trigger may lie, ns (> 0): the
  // server's trigger margin is at most 10 s, and a job waits for its trigger.
  int64_t max_trigger_lead_ns = 15'000'000'000;
  Status Validate() const;
};

// The station's still camera, shared by capture jobs that may overlap: one still at a time.
class StillCamera {
 public:
  // driver: "sim", "gphoto2" or "v4l2", as the Hello names it.
  StillCamera(std::unique_ptr<DslrSource> source, std::string driver);
  // Takes one still now; errors say which camera failed.
  Result<DslrStill> Capture();
  const std::string& driver() const { return driver_; }
  const std::string& description() const { return description_; }

 private:
  std::mutex mu_;
  std::unique_ptr<DslrSource> source_;
  std::string driver_, description_;
};

// A simulated station in a changing world (common/sim/sim_world.h): the world file, and which of
// its generations the devices show.
struct ChangingWorld {
  std::string path;
  // The generation the depth camera's frames show.
  std::function<Result<int>()> shown_generation;
  // Whether the still camera has the view of a generation ready; empty when it needs none.
  std::function<bool(int64_t generation)> still_ready;
  // True while the camera or the still camera does not show the world's current generation yet.
  bool Settling() const;
};

// What one capture reads from the station. Everything referred to outlives the job.
struct CaptureDevices {
  const FrameRing* ring = nullptr;
  // The still camera; null when the station has none.
  std::shared_ptr<StillCamera> still;
  // One IR frame from the camera thread (calibration captures).
  std::function<Result<IrFrame>()> capture_ir;
  // Set for a simulated station in a changing world.
  const ChangingWorld* world = nullptr;
};

struct CaptureJob {
  net::CaptureCommand command;
  int station_id = 0;
  // The clock estimate when the command came; it maps T onto the node clock and back.
  ClockEstimate clock;
};

struct CaptureOutput {
  net::CaptureResult result;
  // The bytes of result.blobs, in order.
  std::vector<std::string> blobs;
};

// Waits until the frames after T have reached the ring (at most late_frames_grace_ns after they
// are due), chooses them (ChooseFrames), takes the still at T, and fills the reply.
CaptureOutput RunCaptureJob(const CaptureJobOptions& options, const CaptureJob& job, const CaptureDevices& devices);

// The reply to a command the station cannot take on: ok = false with this error.
net::CaptureResult RefusedCapture(const net::CaptureCommand& command, int station_id, const std::string& error);

// Whether the station can take this command at server time server_now_ns: its trigger no more
// than max_trigger_lead_ns ahead and no older than the frames a ring of ring_capacity frames
// holds, and no more depth frames (0 means 1) than that ring holds. A command from a confused or
// hostile server is refused with the reason, before a job waits for it.
Status CheckCaptureCommand(const CaptureJobOptions& options, const net::CaptureCommand& command, int64_t server_now_ns, size_t ring_capacity);

}  // namespace hair::node
