// Fuzz target: the rig calibration YAML reader (common/io/rig_calibration.h), which reads the rig
// file an operator passes to hair-reconstruct and the server's calibrations folder.
#include <cstddef>
#include <cstdint>
#include <set>

#include "common/io/rig_calibration.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto rig = hair::ReadRigCalibration(hair::fuzz::WriteScratchFile("rig.yaml", {data, size}));
  if (!rig.ok()) {
    HAIR_FUZZ_CHECK(!rig.status().message().empty(), "an error without a message");
    return 0;
  }
  std::set<int> ids;
  for (const auto& s : rig->stations) {
    HAIR_FUZZ_CHECK(s.station_id > 0 && ids.insert(s.station_id).second, "station ids must be positive and unique");
  }
  // What was read writes back and reads again with the same stations, strings and sessions.
  const auto copy = hair::fuzz::ScratchDir() / "rig-copy.yaml";
  const hair::Status written = hair::WriteRigCalibration(copy, *rig);
  HAIR_FUZZ_CHECK(written.ok(), "an accepted rig does not write: " + written.ToString());
  auto again = hair::ReadRigCalibration(copy);
  HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
  HAIR_FUZZ_CHECK(again->stations.size() == rig->stations.size(), "station count changed on a second read");
  HAIR_FUZZ_CHECK(again->source == rig->source && again->created_utc == rig->created_utc, "source or created_utc changed on a second read");
  HAIR_FUZZ_CHECK(again->sessions == rig->sessions, "the sessions changed on a second read");
  return 0;
}
