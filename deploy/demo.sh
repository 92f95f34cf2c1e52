#!/usr/bin/env bash
# Sets everything up and runs the demo: a simulated four-station rig captures a head of hair.
# Writes demo-out/sessions/<UTC>-straight/ (the session, as a real rig writes it),
# demo-out/truth/ (the ground truth) and demo-out/contact_sheet.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
out="${HAIR_DEMO_OUT:-demo-out}"
rm -rf "$out"
./build/server/tools/hair-sim --out "$out" --style wavy --strands 5000 --seed 7
session=$(ls -d "$out"/sessions/*/ | head -n 1)
./build/server/tools/hair-session verify "$session"
echo
echo "session:       $session"
echo "ground truth:  $out/truth/"
echo "contact sheet: $out/contact_sheet.png"
