// Seconds since it was made (or last restarted), on the monotonic clock: the one way a stage or
// a tool times itself.
#pragma once

#include "common/core/clock.h"

namespace hair {

class Stopwatch {
 public:
  Stopwatch() : start_ns_(MonotonicNs()) {}
  void Restart() { start_ns_ = MonotonicNs(); }
  double ElapsedS() const { return double(MonotonicNs() - start_ns_) * 1e-9; }

 private:
  int64_t start_ns_;
};

}  // namespace hair
