// A still camera for the station's high-resolution view: a DSLR over gphoto2 or a V4L2 device
// (webcam, HDMI capture card) standing in for one. Both deliver one JPEG per Capture().
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::node {

struct DslrStill {
  // The camera's own bytes, untouched (gphoto2), or our JPEG encoding of a frame (V4L2).
  std::vector<uint8_t> jpeg;
  // From the JPEG's SOF marker, not by decoding.
  int width = 0, height = 0;
  // "iso", "shutter", "aperture", plus "model", "serial" when known.
  std::map<std::string, std::string> settings;
};

class DslrSource {
 public:
  virtual ~DslrSource() = default;
  // Takes one still now and returns it. Errors name the device and the call that failed.
  virtual Result<DslrStill> Capture() = 0;
  // One line for logs and device listings: driver, model, port.
  virtual std::string Describe() const = 0;
};

}  // namespace hair::node
