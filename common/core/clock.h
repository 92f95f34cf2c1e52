// Clocks: monotonic nanoseconds for timing and UTC strings for session names.
#pragma once

#include <cstdint>
#include <string>

namespace hair {

int64_t MonotonicNs();
int64_t WallClockNs();
// "20261213T183745Z" for session folder names; "2026-12-13T18:37:45.123Z" for manifests.
std::string UtcCompact(int64_t wall_ns);
std::string UtcIso8601(int64_t wall_ns);

}  // namespace hair
