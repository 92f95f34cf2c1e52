#!/usr/bin/env bash
# Sets everything up and runs the demo:
#  1. hair-sim renders a four-station capture of 5,000 wavy strands, with its ground truth and a
#     contact sheet;
#  2. the capture network runs live on this machine: hair-server and four hair-node daemons over
#     ZeroMQ on loopback, each node reading a simulated station through OpenNI2. hairctl triggers
#     a calibration capture set (the simulated board moved in front of each adjacent station pair
#     in turn, as a person would move it) and then a hair capture, into the server's session store;
#  3. hair-fuse fuses the simulated capture and the live one into 360-degree clouds, and hair-eval
#     measures the first against the true surface;
#  4. hair-strands turns the simulated one into 3D strands (masks, skull, automatic 2D strands,
#     lifting, connection analysis, smoothing, merge), and hair-eval scores them against the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
# Only the programs the demo runs and the OpenNI2 plugin they read the simulated stations through;
# deploy/run-tests.sh builds the rest (the tests and benchmarks).
bash deploy/build.sh hair-sim hair-session hair-keys hair-server hair-node hairctl hair-fuse hair-eval hair-strands HairSimDriver
out="${HAIR_DEMO_OUT:-demo-out}"
rm -rf "$out"
mkdir -p "$out"
bin=./build/server/tools

echo "== 1. simulated capture with ground truth"
$bin/hair-sim --out "$out" --style wavy --strands 5000 --seed 7
session=$(ls -d "$out"/sessions/*/ | head -n 1)
$bin/hair-session verify "$session"

echo "== 2. live capture network on loopback, CURVE-encrypted"
keys="$out/keys"
$bin/hair-keys rig --out "$keys" --stations 4 --operators 1 > /dev/null
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
world="$out/world.json"   # what stands in front of the simulated rig; hair-sim --place-board moves the board
plan="--pair-poses 1 --intrinsic-poses 0"
$bin/hair-sim --world "$world" --place-board -1 $plan > /dev/null 2>&1
$bin/hair-server --keys "$keys" --stations tcp://127.0.0.1:5770 --operators tcp://127.0.0.1:5771 --sessions "$out/rig-sessions" \
  --capture-timeout-ms 40000 \
  > "$out/hair-server.log" 2>&1 &
pids+=($!)
for i in 1 2 3 4; do
  ./build/node/hair-node --station "$i" --server tcp://127.0.0.1:5770 \
    --key "$keys/stations/station-$i.key" --server-key "$keys/server.pub" \
    --camera "hairsim://station/$i?strands=3000&style=wavy&seed=7&world=$world" > "$out/hair-node-$i.log" 2>&1 &
  pids+=($!)
done
ctl="$bin/hairctl --server tcp://127.0.0.1:5771 --key $keys/operators/operator-1.key --server-key $keys/server.pub"
for _ in $(seq 1 120); do
  n=$($ctl --json status 2>/dev/null | grep -c '"state": "streaming"' || true)
  [[ "$n" == 4 ]] && break
  sleep 0.5
done
$ctl status
# After the board moves, each station says "starting" until it shows the new world; then capture.
wait_streaming() {
  sleep 1.5
  for _ in $(seq 1 120); do
    n=$($ctl --json status 2>/dev/null | grep -c '"state": "streaming"' || true)
    [[ "$n" == 4 ]] && return 0
    sleep 0.5
  done
  echo "demo: the stations did not all stream again" >&2
  return 1
}
capture() { local label=$1; shift; wait_streaming; $ctl capture --label "$label" "$@"; }
echo "== 2a. calibration capture set: the board in front of each adjacent station pair"
for k in 0 1 2 3; do
  $bin/hair-sim --world "$world" --place-board "$k" $plan
  capture "calib-$k" --calibration --frames 8
done
echo "== 2b. hair capture"
$bin/hair-sim --world "$world" --place-board -1 $plan
capture demo-live --frames 8
$ctl sessions

echo "== 3. fusion: station clouds, background removal, ICP check of the calibration, 360-degree merge"
$bin/hair-fuse session --session "$session" --calibration "$out/truth/rig.yaml" --out "$out/reconstruction"
$bin/hair-eval cloud --cloud "$out/reconstruction/fused.ply" --truth "$out/truth/$(basename "$session")" \
  --calibration "$out/reconstruction/rig-fused.yaml"
live=$(ls -d "$out"/rig-sessions/*-demo-live | head -n 1)
$bin/hair-fuse session --session "$live" --calibration "$out/truth/rig.yaml" --out "$out/reconstruction-live"

echo "== 4. strands: hair masks, skull, automatic 2D strands, lifting, connection analysis, smoothing, merge"
truth_dir="$out/truth/$(basename "$session")"
$bin/hair-strands run --session "$session" --calibration "$out/reconstruction/rig-fused.yaml" --fused "$out/reconstruction" \
  --out "$out/reconstruction/strands"
$bin/hair-eval strands --estimate "$out/reconstruction/strands/strands.hair" --visible "$truth_dir" \
  --calibration "$out/reconstruction/rig-fused.yaml"
$bin/hair-eval skull --skull "$out/reconstruction/strands/skull.json" --truth "$truth_dir" --calibration "$out/reconstruction/rig-fused.yaml"
$bin/hair-eval mask --mask "$out/reconstruction/strands/mask-3.png" --truth "$truth_dir/station-3/hair_mask_dslr.png"
echo
echo "simulated session: $session"
echo "ground truth:      $out/truth/"
echo "contact sheet:     $out/contact_sheet.png"
echo "live sessions:     $out/rig-sessions/ (logs: $out/hair-server.log, $out/hair-node-*.log)"
echo "fused clouds:      $out/reconstruction/fused.ply, $out/reconstruction-live/fused.ply (fusion.json: every step's counts)"
echo "strands:           $out/reconstruction/strands/ (strands.hair, strands.json, skull.json, mask and strand overlays per view)"
