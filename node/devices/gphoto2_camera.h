// A DSLR read through libgphoto2: PTP cameras on USB, and the "directory" driver that browses a
// folder on disk as if it were a camera's card (port "disk:/some/folder").
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"
#include "node/devices/dslr_source.h"

namespace hair::node {

// One camera as gp_camera_autodetect reports it.
struct Gphoto2Detected {
  std::string model;  // "Canon EOS 500D"
  std::string port;   // "usb:001,004"
};

// Which camera to open for `port`. "" takes the first camera detected, preferring a named model
// over a generic class driver ("USB PTP Class Camera") listed for the same port. A port string
// takes the camera detected there; a "disk:" port that autodetect did not list gets the
// "Directory Browse" driver. NotFound names the port and what was detected instead.
Result<Gphoto2Detected> ChooseGphoto2Camera(const std::vector<Gphoto2Detected>& detected, const std::string& port);

// Config widget names that hold a setting, in the order we try them. Settings: "iso",
// "shutter", "aperture", "serial". Empty for any other name.
const std::vector<std::string>& Gphoto2WidgetNames(std::string_view setting);
// The first of Gphoto2WidgetNames(setting) among a camera's widget names, "" when none is there.
std::string ChooseGphoto2Widget(std::string_view setting, const std::vector<std::string>& camera_widgets);

// Settings in one spelling whatever the camera's: "f/8", "8", "F8.0" → "f/8".
std::string NormalizeAperture(std::string_view value);
// "1/125", "1/125s", "0.008" → "1/125"; "30", "30s", "30\"" → "30"; "0.3" → "0.3".
std::string NormalizeShutter(std::string_view value);
// "100", "ISO 100" → "100"; "Auto", "Auto ISO" → "auto".
std::string NormalizeIso(std::string_view value);
// Each normalizer returns anything it cannot read ("bulb", "implicit auto") trimmed, as it came.

// A gphoto2 result code (< 0) as a Status naming the call, what it acted on and
// gp_result_as_string: "gp_camera_capture on Canon EOS 500D at usb:001,004 failed: Could not
// claim the USB device (gphoto2 error -53)". No camera or file → NotFound; busy, claimed, timed
// out or I/O → Unavailable; unsupported or card full → FailedPrecondition; bad parameters or
// unknown port → InvalidArgument; corrupted data → DataLoss; anything else → IoError.
Status Gphoto2Error(std::string_view call, int gp_result, std::string_view what = "");

class Gphoto2Camera final : public DslrSource {
 public:
  // `port` as ChooseGphoto2Camera takes it; a "disk:" folder must exist.
  static Result<std::unique_ptr<Gphoto2Camera>> Open(const std::string& port);
  ~Gphoto2Camera() override;
  Gphoto2Camera(const Gphoto2Camera&) = delete;
  Gphoto2Camera& operator=(const Gphoto2Camera&) = delete;

  // gp_camera_capture, then Download of the new file, deleting it from the card when the driver
  // can delete. The camera must be set to JPEG; a raw file fails with a message saying so.
  Result<DslrStill> Capture() override;
  std::string Describe() const override;  // "gphoto2 Canon EOS 500D at usb:001,004"

  // File names in a folder of the camera ("/" is the top).
  Result<std::vector<std::string>> ListFiles(const std::string& folder);
  // One file's bytes untouched, its JPEG size and the camera settings; then deletes it from the
  // camera when asked and the driver can (a failed delete does not fail the download).
  Result<DslrStill> Download(const std::string& folder, const std::string& name, bool delete_from_camera);

  const std::string& model() const { return detected_.model; }
  const std::string& port() const { return detected_.port; }

 private:
  Gphoto2Camera() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Gphoto2Detected detected_;
};

Result<std::unique_ptr<DslrSource>> OpenGphoto2Camera(const std::string& port);

}  // namespace hair::node
