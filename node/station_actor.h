// The station actor of hair-node (DESIGN §4, STYLE: Services): one thread owns the socket to the
// server, says hello until welcomed, keeps the clock estimate, sends heartbeats, and runs each
// capture command as a capture job. One handler per message the server sends. The Hello and the
// Heartbeat are built by plain functions from plain inputs.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "common/core/status.h"
#include "common/core/types.h"
#include "common/net/clock_sync.h"
#include "common/net/messages.h"
#include "common/net/wire.h"
#include "node/camera_thread.h"
#include "node/capture_job.h"
#include "node/frame_ring.h"

namespace hair::node {

// What the station's devices are, for its Hello.
struct StationDeviceInfo {
  // The OpenNI2 camera.
  std::string camera_uri, camera_serial, camera_name;
  // A simulated station's factory intrinsics; empty for a real camera, which gets nominal ones.
  struct Factory {
    Intrinsics depth, rgb, dslr, ir;
  };
  std::optional<Factory> sim_factory;
  // The still camera: its driver ("sim", "gphoto2", "v4l2"; empty for none) and description.
  std::string dslr_driver, dslr_description;
};

// The Hello a station says until it is welcomed: depth, Kinect RGB, the simulated DSLR, IR for a
// simulated station; depth and Kinect RGB for a real one; then a real still camera.
net::Hello MakeHello(int station_id, const std::string& hostname, const StationDeviceInfo& devices);

struct HeartbeatInputs {
  int station_id = 0;
  // A capture job is running.
  bool capturing = false;
  // A changing simulated world that the devices do not show yet (ChangingWorld::Settling).
  bool settling = false;
  CameraStatus camera;
  ClockEstimate clock;
  // USB attach and detach events since the last heartbeat.
  std::vector<net::UsbEvent> usb_events;
};

// The state is capturing while a job runs, else starting while settling, else streaming.
net::Heartbeat MakeHeartbeat(const HeartbeatInputs& in);

// Small previews of a frame, about width_px wide (every k-th pixel): the colour image as it is;
// depth near-bright over its valid range, black where it has none.
ColorImage ColorPreview(const ColorImage& color, int width_px);
ColorImage DepthPreview(const DepthImage& depth, int width_px);

struct StationActorOptions {
  // 1-based station number.
  int station_id = 1;
  // Heartbeat interval, ms (>= 50).
  int heartbeat_ms = 1000;
  // Clock ping interval once the first pings are out, ms (>= 20).
  int clock_ping_ms = 500;
  // The first pings go out faster, so that a clock estimate is there soon: this many, this often (ms, >= 20).
  int first_pings = 10;
  int first_ping_ms = 100;
  // Hello interval until welcomed, ms (>= 20).
  int hello_ms = 1000;
  // After a duplicate-station refusal, the next hello waits this long, ms (>= hello_ms).
  int duplicate_retry_ms = 2000;
  // How long one turn waits for a message, ms (> 0).
  int poll_ms = 10;
  // Live previews (the newest depth and RGB frame, small JPEGs) for the operator's console: how
  // often, ms (0: none, else 100 or more), and how wide, pixels (16..640).
  int preview_ms = 1000;
  int preview_width_px = 160;
  net::WireLimits limits;
  CaptureJobOptions capture;
  Status Validate() const;
};

// What the actor works with, owned elsewhere (by RunStation, or by a test).
struct StationParts {
  net::Hello hello;
  const FrameRing* ring = nullptr;
  std::function<CameraStatus()> camera_status;
  // One IR frame from the camera thread; empty where there is none.
  std::function<Result<IrFrame>()> capture_ir;
  // The still camera; null for none.
  std::shared_ptr<StillCamera> still;
  // Set for a simulated station in a changing world.
  std::optional<ChangingWorld> world;
  // The USB events since the last call; empty for none.
  std::function<std::vector<net::UsbEvent>()> take_usb_events;
};

class StationActor {
 public:
  // socket: a DEALER connected to the server's station endpoint (with CURVE set up where used).
  StationActor(const StationActorOptions& options, StationParts parts, zmq::socket_t socket);
  // Waits for the capture jobs still running.
  ~StationActor();
  StationActor(const StationActor&) = delete;
  StationActor& operator=(const StationActor&) = delete;

  // Turns until stop is set or the server refuses this station for good; returns that refusal.
  Status Run(const std::atomic<bool>& stop);
  // One turn: the hello, ping and heartbeat that are due, the replies of finished jobs, and at
  // most one message from the server (waiting up to poll_ms for it).
  void Turn();

  // The handlers, one per message the server sends.
  void OnWelcome(const net::Welcome& welcome);
  void OnReject(const net::Reject& reject, uint64_t reply_to);
  void OnClockPong(const net::ClockPong& pong, int64_t t4_node_ns);
  void OnCaptureCommand(const net::CaptureCommand& command, uint64_t message_id);

  bool welcomed() const { return welcomed_; }
  const ClockEstimate& clock() const { return clock_.estimate(); }
  size_t jobs_in_flight() const { return jobs_.size(); }
  // Set once the server refused this station for good (protocol version).
  const std::optional<Status>& refused() const { return refused_; }

 private:
  struct Job {
    uint64_t reply_to = 0;
    std::string capture_id;
    std::vector<uint64_t> repeats;  // the message ids of the same command sent again meanwhile
    std::future<CaptureOutput> output;
  };
  // A capture's output stays for kKeptOutputs more captures, so that a command the server sends
  // again (after this node came back on a new connection) gets the same frames and still.
  static constexpr size_t kKeptOutputs = 2;
  void OnMessage(const net::Message& message);
  void SendDue(int64_t now);
  void SendFinishedJobs();
  void SendOutput(const CaptureOutput& out, uint64_t reply_to);
  void SendPreviews();
  void Send(net::Payload payload, uint64_t reply_to = 0, const std::vector<std::string_view>& blobs = {});

  StationActorOptions options_;
  StationParts parts_;
  zmq::socket_t socket_;
  ClockEstimator clock_;
  std::deque<Job> jobs_;
  std::deque<CaptureOutput> kept_;  // the last finished captures' outputs, newest last
  bool welcomed_ = false;
  std::optional<Status> refused_;
  uint64_t next_id_ = 1, ping_seq_ = 0;
  uint64_t hello_id_ = 0;  // the message id of the last hello sent
  int64_t last_hello_ = 0, last_beat_ = 0, last_ping_ = 0, last_preview_ = 0;
  int pings_sent_ = 0;
};

}  // namespace hair::node
