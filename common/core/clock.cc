#include "common/core/clock.h"

#include <chrono>
#include <cstdio>
#include <ctime>

namespace hair {

int64_t MonotonicNs() { return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

int64_t WallClockNs() { return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count(); }

namespace {
std::tm ToUtc(int64_t wall_ns) {
  std::time_t secs = static_cast<std::time_t>(wall_ns / 1000000000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return tm;
}
}  // namespace

std::string UtcCompact(int64_t wall_ns) {
  std::tm tm = ToUtc(wall_ns);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

std::string UtcIso8601(int64_t wall_ns) {
  std::tm tm = ToUtc(wall_ns);
  char buf[48];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%S", &tm);
  char out[64];
  std::snprintf(out, sizeof(out), "%s.%03dZ", buf, static_cast<int>((wall_ns / 1000000) % 1000));
  return out;
}

}  // namespace hair
