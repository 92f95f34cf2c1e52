// Time in the tests that run the daemons: the waits and timeouts they give the programs under
// test, stretched by HAIR_TEST_TIME_SCALE where every program runs several times slower (the
// sanitizer builds; deploy/run-tests.sh --sanitize sets it). The bounds the tests check on what
// the rig measures (skews, clock offsets, frame times) are not stretched.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace hair::testing {

// 1 unless HAIR_TEST_TIME_SCALE is set; a value that is not a number from 1 to 100 stops the
// test program with a message naming it.
inline double TestTimeScale() {
  static const double scale = [] {
    const char* v = std::getenv("HAIR_TEST_TIME_SCALE");
    if (!v || !*v) return 1.0;
    char* end = nullptr;
    const double s = std::strtod(v, &end);
    if (*end != '\0' || !(s >= 1.0 && s <= 100.0)) {
      std::fprintf(stderr, "HAIR_TEST_TIME_SCALE='%s': expected a number from 1 to 100 (how many times slower the programs run)\n", v);
      std::exit(2);
    }
    return s;
  }();
  return scale;
}

// `ms` stretched by the scale, in milliseconds.
inline int StretchedMs(int ms) { return int(std::lround(ms * TestTimeScale())); }

// The same, as a command-line argument.
inline std::string StretchedMsArg(int ms) { return std::to_string(StretchedMs(ms)); }

// A loop count that waits `n` times as many rounds under the scale.
inline int StretchedCount(int n) { return StretchedMs(n); }

}  // namespace hair::testing
