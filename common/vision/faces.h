// Face detection with an OpenCV cascade classifier, for the priors that need a face: the head box
// of a single hair photo (server/hair) and the front view's face in fusion (server/fusion).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::vision {

// A detection, in the pixels of the image it was found in.
struct FaceRect {
  int x = 0, y = 0, width = 0, height = 0;
  long area() const { return long(width) * height; }
};

struct FaceDetectOptions {
  // The cascade's pyramid step (> 1), the neighbours a detection needs (>= 1) and the smallest
  // face, px (>= 1).
  double scale_factor = 1.1;
  int min_neighbours = 4;
  int min_face_px = 24;
  Status Validate() const;
};

// The faces the cascade (the XML text of an OpenCV cascade classifier, e.g. Debian opencv-data's
// haarcascade_frontalface_default.xml) finds in a width x height grey image, after histogram
// equalisation; largest first, equal ones in the cascade's order. Errors, each starting with
// `who`: bad options, a cascade that does not parse, an image whose pixels do not match its size.
Result<std::vector<FaceRect>> DetectFaces(const FaceDetectOptions& options, const std::string& cascade_xml, std::span<const uint8_t> grey,
                                          int width, int height, const std::string& who);

}  // namespace hair::vision
