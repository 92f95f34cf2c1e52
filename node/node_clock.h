// The node's clock: the one its clock pings, frame times and capture timing are on (DESIGN §4).
// It is the host's monotonic clock plus a step, so that a test bench can make it jump without
// touching the machine's clock (hair-node --clock-step-ms, then SIGUSR1), standing in for a
// clock that jumps on a real station (a resumed virtual machine, a stepped host clock). The step
// is process-wide, as the clock it stands for is.
#pragma once

#include <cstdint>

namespace hair::node {

int64_t NodeClockNs();
// The node clock at a host monotonic time.
int64_t NodeClockFromMonotonicNs(int64_t monotonic_ns);
// Moves the node clock by step_ns (negative: back). Async-signal-safe.
void StepNodeClock(int64_t step_ns);
// The sum of the steps so far, ns.
int64_t NodeClockStepNs();
// Sleeps until the node clock reads node_ns (at the step in force when it is called).
void SleepUntilNodeNs(int64_t node_ns);

}  // namespace hair::node
