// Time in the tests that run the daemons: the waits and timeouts they give the programs under
// test, stretched by HAIR_TEST_TIME_SCALE where every program runs several times slower (the
// sanitizer builds; deploy/run-tests.sh --sanitize sets it). The bounds the tests check on what
// the rig measures (skews, clock offsets, frame times) are not stretched: under a sanitizer the
// simulated stations run at a lower frame rate instead, and a skew bound is half of that rate's
// frame period, as it is at 30 fps.
#pragma once

#include <algorithm>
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

// The simulated Kinects' frame rate in the daemons' tests: 30 fps, as on a rig, divided by the
// scale and rounded to whole frames a second, as a camera's video mode gives it (8 fps under ASan,
// 3 under TSan). Four stations that each render 30 frames a second cannot keep that rate on two
// cores under a sanitizer; their frames then come late and the skews measure the load, not the
// sync.
inline double SimFps() { return std::max(1.0, std::round(30.0 / TestTimeScale())); }

// The hairsim:// query that sets that rate, e.g. "fps=30".
inline std::string SimFpsQuery() {
  char buf[32];
  std::snprintf(buf, sizeof buf, "fps=%g", SimFps());
  return buf;
}

// Half a frame period at SimFps(): the most a station's frame can lie from the trigger when every
// station streams at that rate. 16.7 ms at 30 fps.
inline double HalfFramePeriodMs() { return 500.0 / SimFps(); }

// The skew bound of a capture: half a frame period, plus 2 ms for the clock error (the
// device-to-node mapping and the node-to-server sync on loopback). 18.7 ms at 30 fps.
inline double SkewBoundMs() { return HalfFramePeriodMs() + 2.0; }

}  // namespace hair::testing
