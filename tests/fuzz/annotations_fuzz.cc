// Fuzz target: the strand annotation JSON (common/io/strand_annotations.h), the file an operator
// hands to `hairctl reconstruct --annotations` and hair-strands.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/io/strand_annotations.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto parsed = hair::ParseStrandAnnotations(std::string(reinterpret_cast<const char*>(data), size));
  if (!parsed.ok()) {
    HAIR_FUZZ_CHECK(!parsed.status().message().empty(), "an error without a message");
    return 0;
  }
  const hair::Status valid = hair::ValidateStrandAnnotations(*parsed);
  HAIR_FUZZ_CHECK(valid.ok(), "parsed annotations do not validate: " + valid.ToString());
  // What was read writes back and reads again the same.
  const std::string json = hair::StrandAnnotationsToJson(*parsed);
  auto again = hair::ParseStrandAnnotations(json);
  HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
  HAIR_FUZZ_CHECK(hair::StrandAnnotationsToJson(*again) == json, "annotations changed on a second read");
  return 0;
}
