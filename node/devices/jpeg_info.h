// JPEG marker parsing for the stills a camera hands us: size and layout without decoding, and
// the standard Huffman tables (ITU T.81 Annex K.3) for Motion-JPEG frames that leave them out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "common/core/status.h"

namespace hair::node {

struct JpegInfo {
  int width = 0, height = 0;
  // Colour components in the frame: 1 grey, 3 YCbCr, 4 CMYK.
  int components = 0;
  // Sample precision, bits (8 for every camera we meet, 12 in some medical files).
  int precision_bits = 0;
  // The SOFn marker's second byte: 0xC0 baseline, 0xC1 extended, 0xC2 progressive, 0xC9.. arithmetic.
  uint8_t sof_marker = 0;
  // A DHT segment comes before the first scan.
  bool has_huffman_tables = false;
  // Byte offset of the first SOS marker (its 0xFF).
  size_t first_scan_offset = 0;
  // An EOI marker follows the first scan (trailing padding after it is allowed). False for a
  // file cut short in its image data, which the marker walk alone cannot see.
  bool has_end_marker = false;
  bool arithmetic_coding() const { return sof_marker >= 0xC9; }
};

// Walks the markers from SOI to the first SOS. Fails with InvalidArgument when the bytes are not
// a JPEG and DataLoss when a segment runs past the end or the scan never starts; the message
// names the marker and the byte offset. Does not decode: see has_end_marker for truncation
// inside the image data.
Result<JpegInfo> ReadJpegInfo(std::span<const uint8_t> jpeg);

// Returns the JPEG with one DHT segment holding the four standard tables (luminance and
// chrominance, DC and AC; T.81 Tables K.3 to K.6) inserted just before the first scan, so that a
// Motion-JPEG frame that relies on them becomes a standalone file. Returns the bytes unchanged
// when they already carry tables or use arithmetic coding. `info` must come from ReadJpegInfo on
// the same bytes.
std::vector<uint8_t> InsertDefaultHuffmanTables(std::span<const uint8_t> jpeg, const JpegInfo& info);

}  // namespace hair::node
