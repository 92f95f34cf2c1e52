// Fuzz target: the lossless depth codec's decoder (common/codec/depth_codec.h), which reads
// every depth frame a station sends.
#include <cstddef>
#include <cstdint>

#include "common/codec/depth_codec.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto depth = hair::DecodeDepthLossless({data, size}, 1e-3);
  if (!depth.ok()) return 0;
  // A stream that decodes is a whole frame, and it codes back to the same pixels.
  HAIR_FUZZ_CHECK(depth->width > 0 && depth->height > 0 && depth->data.size() == size_t(depth->width) * size_t(depth->height),
                  "decoded frame size does not match its pixels");
  auto again = hair::DecodeDepthLossless(hair::EncodeDepthLossless(*depth), 1e-3);
  HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
  HAIR_FUZZ_CHECK(again->data == depth->data, "re-encoded frame decodes to other pixels");
  return 0;
}
