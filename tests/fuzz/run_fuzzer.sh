#!/usr/bin/env bash
# Runs one fuzz target the way ctest does: its regression inputs once each, then libFuzzer for
# SECONDS over a scratch copy of its seed corpus. Fails on any finding (ASan, UBSan, a failed
# check, a timeout or running out of memory) and keeps the input in ARTIFACTS. The mutations start
# from a fixed seed (HAIR_FUZZ_SEED, default 1), which narrows what a run tries; libFuzzer still
# follows coverage and timing, so runs on a loaded machine differ. New ground is for the long
# campaign (deploy/fuzz.sh), which seeds at random; its findings come back here as regressions.
#   run_fuzzer.sh FUZZER CORPUS REGRESSIONS SECONDS ARTIFACTS
set -euo pipefail
fuzzer=$1 corpus=$2 regressions=$3 seconds=$4 artifacts=$5
[[ -x "$fuzzer" ]] || { echo "run_fuzzer.sh: $fuzzer is not built (build the hair_fuzzers target)" >&2; exit 1; }
[[ -d "$corpus" && -n "$(ls -A "$corpus")" ]] || { echo "run_fuzzer.sh: seed corpus $corpus is missing or empty" >&2; exit 1; }
mkdir -p "$artifacts"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
opts=(-timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts/")
if [[ -d "$regressions" && -n "$(ls -A "$regressions")" ]]; then
  echo "regressions: $(ls "$regressions" | wc -l) inputs from $regressions"
  "$fuzzer" "${opts[@]}" "$regressions"/*
fi
mkdir "$work/corpus"
cp "$corpus"/* "$work/corpus/"
"$fuzzer" "${opts[@]}" -seed="${HAIR_FUZZ_SEED:-1}" -max_total_time="$seconds" -print_final_stats=1 "$work/corpus" 2>&1 | tee "$work/log"
runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log")
[[ "${runs:-0}" -gt 0 ]] || { echo "run_fuzzer.sh: libFuzzer reported no executions" >&2; exit 1; }
echo "$(basename "$fuzzer"): $runs executions in ${seconds} s, $(grep -E '^#[0-9]+[[:space:]]+DONE' "$work/log" | grep -oE 'cov: [0-9]+ ft: [0-9]+')"
