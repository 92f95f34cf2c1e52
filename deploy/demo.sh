#!/usr/bin/env bash
# Sets everything up and runs the demo of the whole mission on the simulated rig, at preview quality:
#  1. hair-sim writes the ground truth of the head of hair the simulated stations will show (5,000
#     wavy strands), and an offline capture of it with a contact sheet;
#  2. the capture network runs live on this machine: hair-server and four hair-node daemons over
#     ZeroMQ on loopback (CURVE-encrypted), each node reading a simulated station through OpenNI2;
#  3. calibration: hairctl triggers a calibration capture set (the simulated board moved in front of
#     each adjacent station pair, two poses each, as a person would move it), then `hairctl
#     calibrate` calibrates the rig from those captures as a server job. No truth/ file enters the
#     pipeline;
#  4. a hair capture, then `hairctl reconstruct`: the server runs hair-reconstruct as a job (fusion,
#     strands, export, the Blender render, the report) and streams its progress;
#  5. hair-reconstruct again on the same folder with the truth: every stage is reused from the
#     cache, and the accuracy stage scores the reconstruction against the truth.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
# Only the programs the demo runs and the OpenNI2 plugin they read the simulated stations through;
# deploy/run-tests.sh builds the rest (the tests and benchmarks).
bash deploy/build.sh hair-sim hair-session hair-keys hair-server hair-node hairctl hair-reconstruct hair-eval HairSimDriver
out="$(pwd)/${HAIR_DEMO_OUT:-demo-out}"
rm -rf "$out"
mkdir -p "$out"
bin=./build/server/tools
hair="strands=5000&style=wavy&seed=7"   # what the simulated stations show; hair-sim below renders the same

echo "== 1. ground truth of the simulated head of hair"
$bin/hair-sim --out "$out" --style wavy --strands 5000 --seed 7
truth_session=$(ls -d "$out"/sessions/*/ | head -n 1)
truth_dir="$out/truth/$(basename "$truth_session")"

echo "== 2. live capture network on loopback, CURVE-encrypted"
keys="$out/keys"
$bin/hair-keys rig --out "$keys" --stations 4 --operators 1 > /dev/null
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
world="$out/world.json"   # what stands in front of the simulated rig; hair-sim --place-board moves the board
plan="--pair-poses 2 --intrinsic-poses 0"
$bin/hair-sim --world "$world" --place-board -1 $plan > /dev/null 2>&1
$bin/hair-server --keys "$keys" --stations tcp://127.0.0.1:5770 --operators tcp://127.0.0.1:5771 --sessions "$out/rig-sessions" \
  --calibrations "$out/calibrations" --reconstructions "$out/reconstructions" --reconstruct-args="--quality preview" \
  --capture-timeout-ms 40000 > "$out/hair-server.log" 2>&1 &
pids+=($!)
for i in 1 2 3 4; do
  ./build/node/hair-node --station "$i" --server tcp://127.0.0.1:5770 \
    --key "$keys/stations/station-$i.key" --server-key "$keys/server.pub" \
    --camera "hairsim://station/$i?$hair&world=$world" > "$out/hair-node-$i.log" 2>&1 &
  pids+=($!)
done
ctl="$bin/hairctl --server tcp://127.0.0.1:5771 --key $keys/operators/operator-1.key --server-key $keys/server.pub"
# After the board moves, each station says "starting" until it shows the new world; then capture.
wait_streaming() {
  for _ in $(seq 1 240); do
    n=$($ctl --json status 2>/dev/null | grep -c '"state": "streaming"' || true)
    [[ "$n" == 4 ]] && return 0
    sleep 0.5
  done
  echo "demo: the stations did not all stream" >&2
  return 1
}
wait_streaming
$ctl status
capture() { local label=$1; shift; sleep 1.5; wait_streaming; $ctl capture --label "$label" "$@"; }

echo "== 3. calibration: the board in front of each adjacent station pair, two poses each; hairctl calibrate"
calib=()
for k in 0 1 2 3 4 5 6 7; do
  $bin/hair-sim --world "$world" --place-board "$k" $plan
  capture "calib-$k" --calibration --frames 8
  calib+=("$(basename "$(ls -d "$out"/rig-sessions/*-calib-$k)")")
done
$ctl calibrate "${calib[@]}" --name demo-rig
rig="$out/calibrations/demo-rig.yaml"

echo "== 4. hair capture, then hairctl reconstruct (a server job: fusion, strands, export, render, report)"
$bin/hair-sim --world "$world" --place-board -1 $plan
capture demo-live --frames 8
live=$(basename "$(ls -d "$out"/rig-sessions/*-demo-live)")
$ctl reconstruct "$live" --calibration demo-rig
recon="$out/reconstructions/$live"

echo "== 5. the same reconstruction against the truth (the earlier stages are reused from the cache)"
$bin/hair-reconstruct "$out/rig-sessions/$live" --calibration "$rig" --out "$recon" --quality preview --truth "$truth_dir"
$bin/hair-eval calibration --estimate "$rig" --truth "$out/truth/rig.yaml"

echo
echo "report:            $recon/report.html"
echo "renders:           $recon/render.png (and render_station-N.png beside each station's photo)"
echo "strands:           $recon/strands.hair, strands.obj, strands.json; Blender scene: $recon/scene.blend"
echo "accuracy:          $recon/accuracy.json"
echo "live sessions:     $out/rig-sessions/ (logs: $out/hair-server.log, $out/hair-node-*.log)"
echo "rig calibration:   $rig (from the live calibration captures)"
echo "ground truth:      $out/truth/ (contact sheet: $out/contact_sheet.png)"
echo "demo took $(( $(date +%s) - start )) s"
