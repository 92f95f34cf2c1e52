// Lossless depth codec for the wire: a hole mask, a column predictor (each valid pixel against the
// last valid pixel above it), one byte per residual with escapes, zstd as the entropy coder, and
// a checksum of the pixels.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// Stream layout (little endian): "HRDC", u8 version (2), u8 0, u16 width, u16 height, u16 0,
// u32 compressed sizes of the mask, residual and escape sections, u32 valid pixels, u32 escapes,
// u64 checksum of the pixels, u64 checksum of the stream's other bytes, then the three zstd sections.
constexpr size_t kDepthCodecHeaderBytes = 48;

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& depth);
// unit_m is not stored in the stream; the caller passes it from the capture metadata.
// Any truncated, corrupted or foreign stream is an error; the decoder never reads past its input.
Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> stream, double unit_m);

}  // namespace hair
