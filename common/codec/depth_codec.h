// Lossless depth codec for the wire. Kinect depth takes few distinct values, so each pixel is
// coded as its value's rank among the frame's values (frames with many distinct values code values
// directly). Then: a hole mask; a column predictor (each valid pixel against the last valid pixel
// above it); zigzagged residuals as 2-bit codes, with 4-bit overflows and 16-bit escapes for the
// rare large ones; zstd level 1 on each section; and checksums of the pixels and of the stream.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// Stream layout (little endian): "HRDC", u8 version (3), u8 flags (bit 0: ranked), u16 width,
// u16 height, u16 0; u32 compressed sizes of the mask, code, overflow, escape and alphabet
// sections; u32 counts of valid pixels, overflows, escapes and alphabet values; u64 checksum of
// the pixels; u64 checksum of the stream's other bytes; then the five zstd sections.
constexpr size_t kDepthCodecHeaderBytes = 64;

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& depth);
// unit_m is not stored in the stream; the caller passes it from the capture metadata.
// Any truncated, corrupted or foreign stream is an error; the decoder never reads past its input.
Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> stream, double unit_m);

}  // namespace hair
