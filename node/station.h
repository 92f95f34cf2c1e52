// hair-node's station: its options, and RunStation, which wires the parts together (DESIGN §1,
// §4): the camera thread and its frame ring (camera_thread.h), the still camera (devices/), and
// the station actor that owns the socket and runs the capture jobs (station_actor.h).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "common/core/status.h"
#include "common/net/wire.h"

namespace hair::node {

struct StationOptions {
  // 1-based station number; the server refuses two live stations with one number.
  int station_id = 1;
  // The server's station endpoint.
  std::string server_endpoint = "tcp://127.0.0.1:5770";
  // OpenNI2 device: "" for the first, a URI or serial, an .oni file, or "hairsim://station/N?...".
  std::string camera_uri;
  // "sim" renders the DSLR still from the simulated station's scene; "gphoto2[:PORT]" takes it
  // from a camera over libgphoto2 (auto-detected without a port); "v4l2[:/dev/videoN]" from a
  // V4L2 device; "none" captures no still; "auto" is sim for a simulated station, else none.
  std::string dslr = "auto";
  // Frames kept in the ring buffer (90 = 3 s at 30 fps).
  int ring_frames = 90;
  int heartbeat_ms = 1000;
  int clock_ping_ms = 500;
  // Live previews for the operator's web console, ms between them (0: none, else 100 or more).
  int preview_ms = 1000;
  std::string hostname;
  // Also record the camera's streams to this .oni file (openni::Recorder); empty for none.
  std::string record_path;
  // CURVE: this station's key pair (.key) and the server's public key (.pub); or insecure.
  std::string key_file, server_key_file;
  bool insecure = false;
  net::WireLimits limits;
  Status Validate() const;
};

// Runs until stop is set. Returns an error for what it cannot carry on from: no camera, a key
// file it cannot read, the server refusing this station for good (protocol version). Every way
// out stops and joins the camera thread first.
Status RunStation(const StationOptions& options, const std::atomic<bool>& stop);

}  // namespace hair::node
