#!/usr/bin/env bash
# Soak: hair-server and four hair-node daemons (simulated stations through the OpenNI2 driver
# plugin) stream for a while on loopback with a capture every few seconds. Prints the server's
# and the nodes' resident memory (VmRSS) after every capture, the frames each station dropped and
# the captures completed, and at the end each process's growth after the warm-up.
#
#   deploy/soak.sh [--minutes M] [--interval-s S] [--warmup-s W] [--json FILE]
#
# --minutes (default 10) of captures, one every --interval-s (default 10); growth is measured
# from the first sample at or after --warmup-s (default 20). --json also writes the samples and
# the totals to FILE. Environment: HAIR_BUILD (default ./build), HAIR_SOAK_DIR (keys, logs and
# sessions; default a new folder under /tmp, removed at the end), HAIR_SOAK_CAMERA_QUERY (extra
# hairsim:// query, default strands=300), HAIR_TEST_TIME_SCALE (waits and timeouts stretched by it). Exit status 0 when every capture completed whole.
set -euo pipefail
cd "$(dirname "$0")/.."

minutes=10 interval_s=10 warmup_s=20 json_out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --minutes) minutes=$2; shift 2 ;;
    --interval-s) interval_s=$2; shift 2 ;;
    --warmup-s) warmup_s=$2; shift 2 ;;
    --json) json_out=$2; shift 2 ;;
    *) echo "soak: unknown argument '$1'; expected --minutes M, --interval-s S, --warmup-s W or --json FILE" >&2; exit 2 ;;
  esac
done
[[ $minutes =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "soak: --minutes '$minutes' is not a number of minutes" >&2; exit 2; }
[[ $interval_s =~ ^[0-9]+$ && $interval_s -ge 2 ]] || { echo "soak: --interval-s '$interval_s': expected a whole number of seconds, 2 or more" >&2; exit 2; }
[[ $warmup_s =~ ^[0-9]+$ ]] || { echo "soak: --warmup-s '$warmup_s' is not a whole number of seconds" >&2; exit 2; }

build="${HAIR_BUILD:-./build}"
# Under a sanitizer the programs run several times slower (deploy/run-tests.sh --sanitize sets
# HAIR_TEST_TIME_SCALE): the waits and timeouts stretch by it, a whole number (default 1).
time_scale="${HAIR_TEST_TIME_SCALE:-1}"
[[ $time_scale =~ ^[1-9][0-9]*$ ]] || { echo "soak: HAIR_TEST_TIME_SCALE '$time_scale': expected a whole number, 1 or more" >&2; exit 2; }
query="${HAIR_SOAK_CAMERA_QUERY:-strands=300}"
for tool in server/tools/hair-server server/tools/hairctl server/tools/hair-keys node/hair-node; do
  [[ -x "$build/$tool" ]] || { echo "soak: $build/$tool is not built (cmake --build build --target hair-server hairctl hair-keys hair-node)" >&2; exit 2; }
done
if [[ -n "${HAIR_SOAK_DIR:-}" ]]; then
  dir=$HAIR_SOAK_DIR keep=1
  mkdir -p "$dir"
else
  dir=$(mktemp -d /tmp/hair-soak.XXXXXX) keep=0
fi

# Two free loopback ports next to each other.
port=$((20000 + RANDOM % 20000))
while ss -ltnH "( sport = :$port or sport = :$((port + 1)) )" 2>/dev/null | grep -q .; do port=$((port + 2)); done
stations="tcp://127.0.0.1:$port" operators="tcp://127.0.0.1:$((port + 1))"

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  [[ $keep == 1 ]] || rm -rf "$dir"
}
trap cleanup EXIT

"$build/server/tools/hair-keys" rig --out "$dir/keys" --stations 4 --operators 1 > "$dir/keys.log"
mkdir -p "$dir/sessions"
"$build/server/tools/hair-server" --keys "$dir/keys" --stations "$stations" --operators "$operators" --sessions "$dir/sessions" \
  > "$dir/server.log" 2>&1 &
server_pid=$!
pids+=("$server_pid")
node_pids=()
for s in 1 2 3 4; do
  "$build/node/hair-node" --station "$s" --server "$stations" --key "$dir/keys/stations/station-$s.key" --server-key "$dir/keys/server.pub" \
    --camera "hairsim://station/$s?$query" --dslr none > "$dir/node$s.log" 2>&1 &
  node_pids+=($!)
  pids+=($!)
done

ctl() { "$build/server/tools/hairctl" --server "$operators" --key "$dir/keys/operators/operator-1.key" --server-key "$dir/keys/server.pub" --json "$@"; }
# VmRSS of a process, kB (0 once it is gone).
rss_kb() { awk '/^VmRSS:/ {print $2; found=1} END {if (!found) print 0}' "/proc/$1/status" 2>/dev/null || echo 0; }
mb() { awk -v kb="$1" 'BEGIN { printf "%.1f", kb / 1024 }'; }
# The frames each station dropped, as the server's status lists them: "d1 d2 d3 d4".
# A station the status does not list, or a status that did not come, is -1. (hairctl prints its
# error as JSON and exits non-zero, so its output is parsed whatever its exit status.)
dropped() {
  local out
  out=$(ctl --timeout-ms "$((3000 * time_scale))" status 2>/dev/null || true)
  python3 -c '
import json, sys
try:
    stations = json.loads(sys.argv[1]).get("stations", [])
except ValueError:
    stations = []
s = {st["station"]: st.get("frames_dropped", 0) for st in stations}
print(" ".join(str(s.get(i, -1)) for i in (1, 2, 3, 4)))' "$out"
}

streaming=0
for _ in $(seq $((120 * time_scale))); do
  n=$(ctl --timeout-ms "$((1500 * time_scale))" status 2>/dev/null | python3 -c '
import json, sys
print(sum(st["state"] == "streaming" for st in json.load(sys.stdin).get("stations", [])))' 2>/dev/null || echo 0)
  [[ $n == 4 ]] && { streaming=1; break; }
  sleep 0.5
done
[[ $streaming == 1 ]] || { echo "soak: the four stations did not stream within $((60 * time_scale)) s; see $dir/*.log" >&2; keep=1; exit 1; }

captures=$(python3 -c "print(max(1, round($minutes * 60 / $interval_s)))")
completed=0 partial=0 failed=0
samples="" t0=$(date +%s.%N)
printf '%7s %8s %10s %10s %10s %10s %10s  %s\n' "t_s" "capture" "server_MB" "node1_MB" "node2_MB" "node3_MB" "node4_MB" "frames dropped (1 2 3 4)"
for k in $(seq "$captures"); do
  next=$(python3 -c "print($t0 + $k * $interval_s)")
  sleep "$(python3 -c "import time; print(max(0.0, $next - time.time()))")"
  result=$(ctl --timeout-ms "$((20000 * time_scale))" capture --label "soak-$k" --frames 4 --no-dslr 2>/dev/null || true)
  state=$(python3 -c 'import json, sys
try:
    c = json.loads(sys.argv[1])
    print("failed" if not c.get("ok", False) else "partial" if c.get("partial", True) else "whole")
except ValueError:
    print("failed")' "$result")
  case "$state" in whole) completed=$((completed + 1)) ;; partial) partial=$((partial + 1)) ;; *) failed=$((failed + 1)) ;; esac
  t=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
  server_kb=$(rss_kb "$server_pid")
  node_kb=()
  for p in "${node_pids[@]}"; do node_kb+=("$(rss_kb "$p")"); done
  drops=$(dropped)
  printf '%7s %8s %10s %10s %10s %10s %10s  %s\n' "$t" "$state" "$(mb "$server_kb")" "$(mb "${node_kb[0]}")" "$(mb "${node_kb[1]}")" \
    "$(mb "${node_kb[2]}")" "$(mb "${node_kb[3]}")" "$drops"
  samples+="${samples:+,}{\"t_s\":$t,\"capture\":\"$state\",\"server_kb\":$server_kb,\"nodes_kb\":[$(IFS=,; echo "${node_kb[*]}")],\"frames_dropped\":[${drops// /,}]}"
done

summary=$(python3 - "$warmup_s" "[$samples]" "$completed" "$partial" "$failed" "$captures" <<'PY'
import json, sys
warmup, samples = float(sys.argv[1]), json.loads(sys.argv[2])
after = [s for s in samples if s["t_s"] >= warmup] or samples[-1:]
series = {"server": [s["server_kb"] for s in after]}
for i in range(4):
    series[f"node{i + 1}"] = [s["nodes_kb"][i] for s in after]
growth = {name: {"at_warmup_kb": v[0], "end_kb": v[-1], "max_kb": max(v), "growth_kb": max(v) - v[0]} for name, v in series.items()}
print(json.dumps({"captures": int(sys.argv[6]), "completed": int(sys.argv[3]), "partial": int(sys.argv[4]), "failed": int(sys.argv[5]),
                  "warmup_s": warmup, "frames_dropped": samples[-1]["frames_dropped"], "growth": growth, "samples": samples}))
PY
)
python3 - "$summary" <<'PY'
import json, sys
s = json.loads(sys.argv[1])
print(f"captures: {s['completed']} of {s['captures']} whole, {s['partial']} partial, {s['failed']} failed; "
      f"frames dropped per station: {s['frames_dropped']}")
for name, g in s["growth"].items():
    print(f"{name:7s} RSS after the {s['warmup_s']:.0f} s warm-up {g['at_warmup_kb'] / 1024:8.1f} MB, at the end {g['end_kb'] / 1024:8.1f} MB, "
          f"largest growth {g['growth_kb'] / 1024:+7.1f} MB")
PY
[[ -z "$json_out" ]] || echo "$summary" > "$json_out"
[[ $completed == "$captures" ]]
