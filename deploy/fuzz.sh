#!/usr/bin/env bash
# The long fuzzing campaign (README: Testing > Fuzzing): builds the libFuzzer targets (the clang
# build of tests/fuzz, ASan + UBSan), runs each for N minutes, two at a time, over a corpus kept in
# build/fuzz/campaign/<target>/ (seeded from tests/fuzz/corpus/<target>/), and prints per target
# the minutes, executions, libFuzzer's final cov: and ft:, and the finding, if any.
#   bash deploy/fuzz.sh [--minutes N] [--jobs J] [TARGET...]     (default: 10 minutes, 2 jobs, all)
# A finding's input is kept in build/fuzz/artifacts/<target>/; add it to
# tests/fuzz/regressions/<target>/ once the parser is fixed.
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=10 jobs=2 targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --minutes) minutes=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1 (expected --minutes N, --jobs J or target names)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
all=$(sed -n 's/^set(HAIR_FUZZ_TARGETS \(.*\))$/\1/p' tests/fuzz/CMakeLists.txt)
[[ ${#targets[@]} -gt 0 ]] || read -r -a targets <<<"$all"
for t in "${targets[@]}"; do
  [[ " $all " == *" $t "* ]] || { echo "fuzz.sh: unknown target '$t'; the targets are: $all" >&2; exit 2; }
done

[[ -f build/build.ninja ]] || cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build --target hair_fuzzers
bin=build/fuzz/tests/fuzz
camp=build/fuzz/campaign
mkdir -p "$camp"

run() {
  local t=$1 dir=$camp/$1
  mkdir -p "$dir/corpus" build/fuzz/artifacts/"$t"
  cp -n tests/fuzz/corpus/"$t"/* "$dir/corpus/"
  local started=$SECONDS rc=0 dirs=("$dir/corpus")
  [[ -d tests/fuzz/regressions/$t ]] && dirs+=(tests/fuzz/regressions/"$t")
  "$bin/${t}_fuzz" -max_total_time=$((minutes * 60)) -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="build/fuzz/artifacts/$t/" "${dirs[@]}" >"$dir.log" 2>&1 || rc=$?
  echo "$rc $((SECONDS - started))" >"$dir.rc"
}
for t in "${targets[@]}"; do
  while [[ $(jobs -rp | wc -l) -ge $jobs ]]; do wait -n || true; done
  echo "fuzz.sh: $t for $minutes min (log $camp/$t.log)"
  run "$t" &
done
wait

printf '%-12s %8s %12s %7s %7s  %s\n' target minutes executions cov ft finding
failed=0
for t in "${targets[@]}"; do
  read -r rc secs <"$camp/$t.rc"
  log=$camp/$t.log
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+[[:space:]]' "$log" | tail -1)
  cov=$(grep -oE 'cov: [0-9]+' <<<"$last" | cut -d' ' -f2)
  ft=$(grep -oE 'ft: [0-9]+' <<<"$last" | cut -d' ' -f2)
  finding=none
  if [[ $rc -ne 0 ]]; then
    failed=1
    finding="$(grep -m1 -E 'ERROR: |runtime error|fuzz check failed' "$log" || echo "exit $rc") -> $(grep -oE 'Test unit written to .*' "$log" | tail -1)"
  fi
  printf '%-12s %8.1f %12s %7s %7s  %s\n' "$t" "$(awk "BEGIN { print $secs / 60 }")" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$finding"
done
exit $failed
