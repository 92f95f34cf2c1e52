#include "node/node_clock.h"

#include <atomic>
#include <chrono>
#include <thread>

#include "common/core/clock.h"

namespace hair::node {
namespace {

std::atomic<int64_t> g_step_ns{0};
static_assert(std::atomic<int64_t>::is_always_lock_free, "StepNodeClock runs in a signal handler");

}  // namespace

int64_t NodeClockNs() { return NodeClockFromMonotonicNs(MonotonicNs()); }

int64_t NodeClockFromMonotonicNs(int64_t monotonic_ns) { return monotonic_ns + g_step_ns.load(std::memory_order_relaxed); }

void StepNodeClock(int64_t step_ns) { g_step_ns.fetch_add(step_ns, std::memory_order_relaxed); }

int64_t NodeClockStepNs() { return g_step_ns.load(std::memory_order_relaxed); }

void SleepUntilNodeNs(int64_t node_ns) {
  const int64_t monotonic_ns = node_ns - NodeClockStepNs();
  std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(monotonic_ns)));
}

}  // namespace hair::node
