#!/usr/bin/env bash
# Installs the dependencies (deploy/install-deps.sh), builds hair-rig into ./build and installs
# the OpenNI2 driver plugin for simulated stations.
#   bash deploy/build.sh                 everything: libraries, programs, tests and benchmarks
#   bash deploy/build.sh TARGET...       only these targets and what they need (deploy/demo.sh)
# Set HAIR_SKIP_DEPS=1 to skip the apt step on a machine that already has them.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${HAIR_SKIP_DEPS:-0}" != 1 ]]; then
  bash deploy/install-deps.sh
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
if [[ $# -gt 0 ]]; then
  cmake --build build -j "$(nproc)" --target "$@"
else
  cmake --build build -j "$(nproc)"
fi
# The simulated-station OpenNI2 driver goes into OpenNI2's driver repository (needs root).
cmake --install build --component openni2-driver
