// One rectangle of a JPEG as 8-bit grey, decoded without the rest of the image: libjpeg-turbo
// skips the rows above it and crops the columns, so only the entropy decoding of the rows above
// is paid for. A board found in a DSLR still at a quarter of its size is refined this way.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"

namespace hair {

struct GrayRegion {
  int x0 = 0, y0 = 0, width = 0, height = 0;  // where the pixels sit in the full image
  int full_width = 0, full_height = 0;
  std::vector<uint8_t> pixels;                // width x height (x 3 for RGB), row-major
};

// The rectangle is clipped to the image; it may come back a little wider, starting on the
// JPEG's block boundary. A corrupt or truncated JPEG, even one libjpeg would only warn about,
// is a DataLoss error.
Result<GrayRegion> DecodeJpegGrayRegion(std::span<const uint8_t> jpeg, int x0, int y0, int width, int height);
// The same rectangle as interleaved 8-bit RGB (3 bytes per pixel): the DSLR texture of a head.
Result<GrayRegion> DecodeJpegRgbRegion(std::span<const uint8_t> jpeg, int x0, int y0, int width, int height);

}  // namespace hair
