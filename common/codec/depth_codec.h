// Lossless depth codec for the wire: hole runs, a LOCO-I (MED) predictor and adaptive
// Golomb-Rice coding with a run mode, as in JPEG-LS, plus a checksum of the pixels.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// Stream layout (little endian): "HRDC", u8 version (1), u8 0, u16 width, u16 height, u16 0,
// u32 payload bytes, u64 checksum of the pixels, then the payload.
constexpr size_t kDepthCodecHeaderBytes = 24;

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& depth);
// unit_m is not stored in the stream; the caller passes it from the capture metadata.
// Any truncated, corrupted or foreign stream is an error; the decoder never reads past its input.
Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> stream, double unit_m);

}  // namespace hair
