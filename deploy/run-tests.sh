#!/usr/bin/env bash
# Sets everything up and runs the test suite: unit, integration and realdata tests.
# Tests labelled `hardware` need a real Kinect, DSLR or V4L2 device and are left out.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh   # everything: the programs, the tests and the benchmarks
cd build
ctest -LE hardware --output-on-failure -j "$(nproc)" --timeout 900
