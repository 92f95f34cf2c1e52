// Fuzz target: the DSLR still as the node and the server read it: the marker walk and Huffman
// table insertion (node/devices/jpeg_info.h), and the region and reduced decoders
// (common/codec/jpeg_region.h, image_codec.h) that board refinement and texturing use.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "common/codec/image_codec.h"
#include "common/codec/jpeg_region.h"
#include "node/devices/jpeg_info.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> jpeg(data, size);
  auto info = hair::node::ReadJpegInfo(jpeg);
  if (info.ok()) {
    HAIR_FUZZ_CHECK(info->first_scan_offset < size, "the first scan lies past the end");
    if (!info->has_huffman_tables && !info->arithmetic_coding()) {
      const std::vector<uint8_t> fixed = hair::node::InsertDefaultHuffmanTables(jpeg, *info);
      auto again = hair::node::ReadJpegInfo(fixed);
      HAIR_FUZZ_CHECK(again.ok() && again->has_huffman_tables, "the tables inserted are not found");
      HAIR_FUZZ_CHECK(again->width == info->width && again->height == info->height, "inserting tables changed the size");
    }
  }
  auto gray = hair::DecodeJpegGrayRegion(jpeg, 8, 8, 24, 16);
  if (gray.ok()) {
    HAIR_FUZZ_CHECK(gray->pixels.size() == size_t(gray->width) * size_t(gray->height), "grey region size");
    HAIR_FUZZ_CHECK(gray->x0 + gray->width <= gray->full_width && gray->y0 + gray->height <= gray->full_height, "region past the image");
  }
  auto rgb = hair::DecodeJpegRgbRegion(jpeg, 0, 0, 16, 16);
  if (rgb.ok()) HAIR_FUZZ_CHECK(rgb->pixels.size() == size_t(rgb->width) * size_t(rgb->height) * 3, "RGB region size");
  // The quarter-size decode board detection runs on a still (OpenCV's JPEG decoder): only on
  // what the marker walk takes for a JPEG, so that the fuzzer does not wander into OpenCV's other formats.
  if (info.ok()) {
    int w = 0, h = 0;
    auto reduced = hair::DecodeGrayReduced(jpeg, 4, &w, &h);
    if (reduced.ok()) HAIR_FUZZ_CHECK(reduced->size() == size_t(w) * size_t(h) && std::max(w, h) <= (std::max(info->width, info->height) + 3) / 4 + 1,
                      "reduced image size");
  }
  return 0;
}
