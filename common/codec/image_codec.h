// Image encode and decode: 16-bit PNG depth, 8-bit PNG/JPEG colour (OpenCV imgcodecs).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

using Bytes = std::vector<uint8_t>;

Result<Bytes> EncodeDepthPng(const DepthImage& depth);
// unit_m is not stored in the PNG; the caller passes the session's depth unit.
Result<DepthImage> DecodeDepthPng(std::span<const uint8_t> png, double unit_m);
// Single-channel 8-bit image (counts, masks, IR) as PNG.
Result<Bytes> EncodeGrayPng(int width, int height, std::span<const uint8_t> gray);
Result<std::vector<uint8_t>> DecodeGrayPng(std::span<const uint8_t> png, int* width, int* height);
// Any PNG or JPEG as 8-bit grey (colour is converted).
Result<std::vector<uint8_t>> DecodeGray(std::span<const uint8_t> bytes, int* width, int* height);
// The same, shrunk by `factor` (2, 4 or 8) as it decodes: a JPEG's DCT scaling, several times
// faster than a full decode; other formats are decoded and resized.
Result<std::vector<uint8_t>> DecodeGrayReduced(std::span<const uint8_t> bytes, int factor, int* width, int* height);
Result<Bytes> EncodeColorPng(const ColorImage& image);
Result<Bytes> EncodeColorJpeg(const ColorImage& image, int quality = 92);
// Decodes PNG or JPEG colour into RGB.
Result<ColorImage> DecodeColor(std::span<const uint8_t> bytes);

}  // namespace hair
