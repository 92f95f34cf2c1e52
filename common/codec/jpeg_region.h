// One rectangle of a JPEG, as 8-bit grey or RGB, decoded without the rest of the image: libjpeg-turbo
// skips the rows above it and crops the columns, so only the entropy decoding of the rows above
// is paid for. A board found in a DSLR still at a quarter of its size is refined this way.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair {

struct JpegRegion {
  int x0 = 0, y0 = 0, width = 0, height = 0;  // where the pixels sit in the full image
  int full_width = 0, full_height = 0;
  std::vector<uint8_t> pixels;  // width x height, 1 byte (grey) or 3 (RGB) per pixel, row-major
};

// The rectangle is clipped to the image; it may come back a little wider, starting on the
// JPEG's block boundary. A corrupt or truncated JPEG, even one libjpeg would only warn about,
// is a DataLoss error.
Result<JpegRegion> DecodeJpegGrayRegion(std::span<const uint8_t> jpeg, int x0, int y0, int width, int height);
// The same rectangle as interleaved 8-bit RGB (3 bytes per pixel): the DSLR texture of a head.
Result<JpegRegion> DecodeJpegRgbRegion(std::span<const uint8_t> jpeg, int x0, int y0, int width, int height);

// The most pixels a still may have for the decoders here to decode it: 160 megapixels, beyond
// any DSLR sensor. A progressive JPEG is decoded through a buffer of every coefficient of the
// image, about 6 bytes a pixel, so a 1 kB file that declares 60000 x 60000 pixels would
// otherwise take gigabytes before the first row.
inline constexpr int64_t kMaxImagePixels = 160'000'000;

struct ImageSize {
  int width = 0, height = 0;
};
// The size a JPEG's header declares (its frame header, read by libjpeg); DataLoss when the
// header does not read.
Result<ImageSize> ReadJpegSize(std::span<const uint8_t> jpeg);
// Fails with DataLoss, naming `what`, when a JPEG or PNG declares more than kMaxImagePixels
// (or a zero side); other formats and buffers too short to tell pass.
Status CheckDeclaredImageSize(std::span<const uint8_t> bytes, const std::string& what);

}  // namespace hair
