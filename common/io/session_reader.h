// Reads one station's frames and device description out of a session folder (DESIGN §5).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"
#include "common/io/session_store.h"

namespace hair {

// station-<n>/device.json: what the node knew about its devices.
struct DeviceInfo {
  std::string kind;    // "depth", "kinect_rgb", "dslr", "ir"
  std::string driver;  // "openni2", "gphoto2", "v4l2", "sim"
  std::string serial;
  std::string model;
  Intrinsics factory_intrinsics;
};
struct StationDevices {
  int station_id = 0;
  std::string hostname;
  std::vector<DeviceInfo> devices;
  const DeviceInfo* Find(const std::string& kind) const;
};
std::string StationDevicesToJson(const StationDevices& d);
Result<StationDevices> StationDevicesFromJson(const std::string& json, const std::string& where);

struct StationFrames {
  int station_id = 0;
  DepthImage depth;
  std::vector<uint8_t> depth_count;
  ColorImage kinect_rgb;
  std::vector<uint8_t> dslr_jpeg;  // the camera's own bytes
  std::vector<uint8_t> ir;         // calibration sessions only, empty otherwise
  int ir_width = 0, ir_height = 0;
  StationDevices devices;
};

// The relative file names a station writes.
std::string StationFolder(int station_id);

// Loads station-<n>/ of a session. Decodes PNGs; leaves the DSLR JPEG as bytes.
Result<StationFrames> LoadStationFrames(const std::filesystem::path& session_dir, const SessionManifest& manifest, int station_id);

}  // namespace hair
