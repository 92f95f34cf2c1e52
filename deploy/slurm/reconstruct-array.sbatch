#!/usr/bin/env bash
# A Slurm job array that reconstructs a folder of hair sessions: task i runs one hair-reconstruct
# on the i-th session (issue 14 item 6). Submit with deploy/slurm/README.md:
#   sbatch --array=0-N reconstruct-array.sbatch SESSIONS RIG OUT [hair-reconstruct options...]
# SESSIONS is a folder of session folders (their hair sessions, sorted by name, are tasks 0..N)
# or a file listing one session folder per line. Task i writes OUT/<session>/, with
# hair-reconstruct's JSON progress in OUT/<session>.jsonl and its log in OUT/<session>.log.
# Options after OUT go to every hair-reconstruct (e.g. --quality preview --no-render).
# $HAIR_RECONSTRUCT names the executable (default: hair-reconstruct on PATH).
# `reconstruct-array.sbatch --list SESSIONS` prints the tasks and the --array range.
#SBATCH --job-name=hair-reconstruct
#SBATCH --cpus-per-task=2
#SBATCH --mem=6G
#SBATCH --time=01:00:00
#SBATCH --output=hair-reconstruct-%A_%a.out
set -euo pipefail

die() {
  echo "reconstruct-array: $*" >&2
  exit 2
}

# The hair sessions of a folder (those whose manifest says CAPTURE_KIND_HAIR), or a list file's lines.
list_sessions() {
  local from=$1
  if [[ -f $from ]]; then
    grep -v '^[[:space:]]*\(#\|$\)' "$from"
  elif [[ -d $from ]]; then
    local m
    for m in "$from"/*/manifest.json; do
      [[ -e $m ]] || continue
      grep -q '"kind": *"CAPTURE_KIND_HAIR"' "$m" && dirname "$m"
    done | LC_ALL=C sort
  else
    die "$from is neither a folder of sessions nor a list file"
  fi
}

if [[ ${1:-} == --list ]]; then
  [[ $# -eq 2 ]] || die "usage: reconstruct-array.sbatch --list SESSIONS"
  mapfile -t sessions < <(list_sessions "$2")
  [[ ${#sessions[@]} -gt 0 ]] || die "no hair session in $2"
  for i in "${!sessions[@]}"; do echo "$i ${sessions[$i]}"; done
  echo "submit with: sbatch --array=0-$((${#sessions[@]} - 1)) reconstruct-array.sbatch $2 RIG OUT" >&2
  exit 0
fi

[[ $# -ge 3 ]] || die "usage: sbatch --array=0-N reconstruct-array.sbatch SESSIONS RIG OUT [hair-reconstruct options...]"
sessions_from=$1 rig=$2 out=$3
shift 3
[[ -n ${SLURM_ARRAY_TASK_ID:-} ]] || die "no SLURM_ARRAY_TASK_ID: submit with sbatch --array=0-N (reconstruct-array.sbatch --list SESSIONS gives N)"
[[ -f $rig ]] || die "rig file $rig does not exist"
mapfile -t sessions < <(list_sessions "$sessions_from")
task=$SLURM_ARRAY_TASK_ID
[[ $task -lt ${#sessions[@]} ]] || die "task $task, but $sessions_from has ${#sessions[@]} hair sessions (0..$((${#sessions[@]} - 1)))"
session=${sessions[$task]}
name=$(basename "$session")
exe=${HAIR_RECONSTRUCT:-hair-reconstruct}
mkdir -p "$out"

echo "task $task of job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname): $session -> $out/$name"
start=$(date +%s.%N)
set +e
"$exe" "$session" --calibration "$rig" --out "$out/$name" --json "$@" >"$out/$name.jsonl" 2>"$out/$name.log"
code=$?
set -e
end=$(date +%s.%N)
echo "task $task: hair-reconstruct exited $code after $(awk "BEGIN { printf \"%.1f\", $end - $start }") s; last line: $(tail -n 1 "$out/$name.jsonl" 2>/dev/null)"
exit $code
