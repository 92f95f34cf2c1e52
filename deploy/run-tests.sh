#!/usr/bin/env bash
# Sets everything up and runs the test suite: unit, integration and realdata tests.
# Tests labelled `hardware` need a real Kinect, DSLR or V4L2 device and are left out.
#   bash deploy/run-tests.sh                                   the suite, in ./build
#   bash deploy/run-tests.sh --sanitize [address|thread] [--targets "T ..."] [-R REGEX]
#       the suite built and run under ASan + UBSan (address, the default) in ./build-asan, or under
#       ThreadSanitizer in ./build-tsan; --targets builds only those targets (and what they need),
#       -R runs only the tests whose names match. The browser and fuzz tests are left out of
#       sanitizer runs (the fuzzers have their own ASan build).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${1:-}" != --sanitize ]]; then
  bash deploy/build.sh   # everything: the programs, the tests and the benchmarks
  cd build
  ctest -LE hardware --output-on-failure -j "$(nproc)" --timeout 900
  exit
fi
shift
kind=address
if [[ $# -gt 0 && "$1" != -* ]]; then kind=$1; shift; fi
# How many times slower the programs run under the sanitizer: the daemons' tests stretch their
# waits and timeouts by it (tests/support/test_time.h); set HAIR_TEST_TIME_SCALE to override.
case "$kind" in
  address) dir=build-asan; scale=4 ;;
  thread) dir=build-tsan; scale=10 ;;
  *) echo "run-tests.sh: --sanitize '$kind': expected address or thread" >&2; exit 2 ;;
esac
select=()
targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -R) select=(-R "$2"); shift 2 ;;
    --targets) read -r -a targets <<< "$2"; shift 2 ;;
    *) echo "run-tests.sh: unknown argument '$1' (expected --sanitize [address|thread] [--targets \"T ...\"] [-R REGEX])" >&2; exit 2 ;;
  esac
done
if [[ "${HAIR_SKIP_DEPS:-0}" != 1 ]]; then bash deploy/install-deps.sh; fi
# The plain build's hair-sim makes the input sessions of the one test that needs many DSLR stills
# (HAIR_TEST_FIXTURE_SIM, tests/support/test_data.h), and its OpenNI2 driver is the one the
# sanitized nodes load (OpenNI2 has one driver repository); deploy/build.sh installs it.
HAIR_SKIP_DEPS=1 bash deploy/build.sh hair-sim HairSimDriver
export HAIR_TEST_FIXTURE_SIM="$(pwd)/build/server/tools/hair-sim"
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHAIR_SANITIZE="$kind" -DHAIR_BUILD_BENCHMARKS=OFF
# Set before the build too: the build runs each test program to list its tests.
supp="$(pwd)/tests/sanitizers"
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# history_size=7: the longest access history, so that the earlier access of a report still has its
# stack; a report whose earlier stack is lost cannot be matched to the tsan.supp lines (libsodium's
# and libzmq's hand-overs showed so on a loaded run).
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=7:suppressions=$supp/tsan.supp"
export HAIR_TEST_TIME_SCALE="${HAIR_TEST_TIME_SCALE:-$scale}"
cmake --build "$dir" -j "$(nproc)" ${targets[@]+--target "${targets[@]}"}
cd "$dir"
# With --targets, the tests of the targets left unbuilt are not run (ctest names them *_NOT_BUILT).
skip=()
if [[ ${#targets[@]} -gt 0 ]]; then skip=(-E _NOT_BUILT); fi
ctest -LE "hardware|browser|fuzz" "${select[@]}" ${skip[@]+"${skip[@]}"} --output-on-failure -j "$(nproc)" --timeout 1800
