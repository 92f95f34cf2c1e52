#!/usr/bin/env bash
# Reconstructs a folder of hair sessions on one machine with GNU parallel, one hair-reconstruct
# per session, N at a time (issue 14 item 6):
#   deploy/parallel/reconstruct-all.sh SESSIONS RIG OUT [-j N] [-- hair-reconstruct options...]
# SESSIONS is a folder of session folders (its hair sessions are taken) or a file listing one
# session folder per line. Each session writes OUT/<session>/, with hair-reconstruct's JSON
# progress in OUT/<session>.jsonl and its log in OUT/<session>.log; OUT/parallel.joblog is GNU
# parallel's record of every run (exit code, wall time). -j defaults to 1: hair-reconstruct uses
# both cores of the rig's server itself. $HAIR_RECONSTRUCT names the executable (default:
# hair-reconstruct on PATH). Exits 0 when every session was reconstructed, else 1.
set -euo pipefail

die() {
  echo "reconstruct-all: $*" >&2
  exit 2
}

[[ $# -ge 3 ]] || die "usage: reconstruct-all.sh SESSIONS RIG OUT [-j N] [-- hair-reconstruct options...]"
sessions_from=$1 rig=$2 out=$3
shift 3
jobs=1
while [[ $# -gt 0 ]]; do
  case $1 in
    -j) jobs=${2:?-j needs a number}; shift 2 ;;
    -j*) jobs=${1#-j}; shift ;;
    --) shift; break ;;
    *) die "unknown option $1 (hair-reconstruct's options go after --)" ;;
  esac
done
[[ $jobs =~ ^[1-9][0-9]*$ ]] || die "-j $jobs: give a whole number of parallel runs"
command -v parallel >/dev/null || die "GNU parallel is not installed (apt-get install parallel)"
[[ -f $rig ]] || die "rig file $rig does not exist"
exe=${HAIR_RECONSTRUCT:-hair-reconstruct}
command -v "$exe" >/dev/null || die "$exe not found: put hair-reconstruct on PATH or set HAIR_RECONSTRUCT"

sessions=()
if [[ -f $sessions_from ]]; then
  mapfile -t sessions < <(grep -v '^[[:space:]]*\(#\|$\)' "$sessions_from")
elif [[ -d $sessions_from ]]; then
  for m in "$sessions_from"/*/manifest.json; do
    [[ -e $m ]] || continue
    grep -q '"kind": *"CAPTURE_KIND_HAIR"' "$m" && sessions+=("$(dirname "$m")")
  done
else
  die "$sessions_from is neither a folder of sessions nor a list file"
fi
[[ ${#sessions[@]} -gt 0 ]] || die "no hair session in $sessions_from"
mkdir -p "$out"
rig=$(realpath "$rig")
out=$(realpath "$out")

echo "reconstruct-all: ${#sessions[@]} sessions, $jobs at a time, into $out"
# {} is the session folder (parallel quotes it), {/} its name; the rest is quoted here.
q() { printf '%q' "$1"; }
cmd="$(q "$exe") {} --calibration $(q "$rig") --out $(q "$out")/{/} --json"
for a in "$@"; do cmd+=" $(q "$a")"; done
cmd+=" >$(q "$out")/{/}.jsonl 2>$(q "$out")/{/}.log"
set +e
# --halt never: one failed session does not stop the rest.
printf '%s\n' "${sessions[@]}" | parallel --will-cite -j "$jobs" --halt never --joblog "$out/parallel.joblog" "$cmd"
failed=$?
set -e
for s in "${sessions[@]}"; do
  name=$(basename "$s")
  last=$(tail -n 1 "$out/$name.jsonl" 2>/dev/null || true)
  case $last in
    *'"event":"done"'*) echo "ok      $name -> $out/$name" ;;
    *) echo "FAILED  $name: ${last:-no output} (log $out/$name.log)" ;;
  esac
done
[[ $failed -eq 0 ]] || { echo "reconstruct-all: $failed of ${#sessions[@]} sessions failed" >&2; exit 1; }
