// Fuzz target: the strand file readers (common/io/hair_format.h): Cem Yuksel's HAIR format and
// USC-HairSalon .data, both run on every input.
#include <cstddef>
#include <cstdint>

#include "common/io/hair_format.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  if (auto hair = hair::ParseHair(bytes, "fuzz.hair"); hair.ok()) {
    size_t points = 0;
    for (const auto& s : hair->ToStrands()) points += s.points.size();
    HAIR_FUZZ_CHECK(points == hair->num_points(), "strands do not hold the file's points");
    // What was read writes back and reads again byte for byte.
    const std::vector<uint8_t> written = hair::SerializeHair(*hair);
    auto again = hair::ParseHair(written, "fuzz.hair");
    HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
    HAIR_FUZZ_CHECK(hair::SerializeHair(*again) == written, "HAIR file changed on a second read");
  } else {
    HAIR_FUZZ_CHECK(!hair.status().message().empty(), "an error without a message");
  }
  if (auto usc = hair::ParseUscData(bytes, "fuzz.data"); usc.ok()) {
    const std::vector<uint8_t> written = hair::SerializeUscData(*usc);
    auto again = hair::ParseUscData(written, "fuzz.data");
    HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
    HAIR_FUZZ_CHECK(again->size() == usc->size(), ".data strand count changed on a second read");
  }
  return 0;
}
