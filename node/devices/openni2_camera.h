// An RGB-D camera read through OpenNI2: real Kinects (PS1080), .oni recordings (OniFile) and
// simulated stations (our plugin) all come through this one path.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::node {

struct OpenNiDeviceInfo {
  std::string uri, vendor, name;
  int usb_vendor_id = 0, usb_product_id = 0;
};

// Starts OpenNI2 (once per process) and lists the devices its drivers found.
Result<std::vector<OpenNiDeviceInfo>> ListOpenNiDevices();

struct DepthFrame {
  DepthImage depth;
  uint64_t device_timestamp_us = 0;
  int frame_index = 0;
  int64_t host_monotonic_ns = 0;  // node clock when the frame was read
};

struct ColorFrame {
  ColorImage color;
  uint64_t device_timestamp_us = 0;
  int frame_index = 0;
  int64_t host_monotonic_ns = 0;
};

struct OpenNiCameraOptions {
  // "" for the first device, a device URI, "serial:SERIAL", an .oni path, or "hairsim://station/N".
  std::string uri;
  bool color = true;
  // Ask the device to register depth to colour where it supports it.
  bool register_depth_to_color = true;
  Status Validate() const { return Status::Ok(); }
};

class OpenNiCamera {
 public:
  static Result<std::unique_ptr<OpenNiCamera>> Open(const OpenNiCameraOptions& options);
  ~OpenNiCamera();
  OpenNiCamera(const OpenNiCamera&) = delete;
  OpenNiCamera& operator=(const OpenNiCamera&) = delete;

  const OpenNiDeviceInfo& info() const { return info_; }
  const std::string& serial() const { return serial_; }
  bool depth_registered() const { return depth_registered_; }
  double fps() const { return fps_; }
  // Waits up to timeout_ms for the next frame.
  Result<DepthFrame> ReadDepth(int timeout_ms = 2000);
  Result<ColorFrame> ReadColor(int timeout_ms = 2000);
  // Waits on both streams and reads the next depth frame into *depth, with the newest colour frame
  // read so far in *latest_color (empty until one arrives). Never lets one stream queue up while
  // waiting on the other. Both images keep their buffers when the size is unchanged: the camera
  // thread reads 30 frames a second at real-time priority, and a fresh buffer per frame is an
  // allocation and a page fault per page.
  Status ReadDepthKeepingColor(DepthFrame* depth, ColorFrame* latest_color, int timeout_ms = 2000);
  // One IR frame (the Kinect's IR camera, 8-bit, projector as the device has it) for calibrating
  // the depth camera. The Kinect cannot stream IR and colour together, so the colour stream
  // stops for the IR frame and starts again; call it from the thread that reads the frames.
  Result<std::vector<uint8_t>> CaptureIr(int* width, int* height, int timeout_ms = 3000);
  // An integer device property (a driver's own, such as the simulated world generation).
  Result<int> IntProperty(int id);
  // Records the open streams to an .oni file with openni::Recorder until StopRecording.
  Status StartRecording(const std::string& path);
  void StopRecording();

 private:
  OpenNiCamera() = default;
  Status ReadDepthInto(DepthFrame* out, int timeout_ms);
  Status ReadColorInto(ColorFrame* out, int timeout_ms);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  OpenNiDeviceInfo info_;
  std::string serial_;
  bool depth_registered_ = false;
  double fps_ = 0;
};

}  // namespace hair::node
