#!/usr/bin/env bash
# Measures the strand stage (issue 13) on simulated sessions, as a real rig runs it: per rig seed a
# rig calibrated by hair-calibrate from rendered board sessions (no truth/ file enters the
# pipeline), then per style a 30,000-strand hair session, hair-fuse, and hair-strands run three ways:
# automatic 2D strands with the default segmentation, the same with the thesis's segmentation, and
# manual strands from emulated annotations (hair-eval annotate: about 30 true visible strands per
# view, 2 px of noise); and beside them the automatic strands with their hidden root parts drawn
# as one curve (--root-path curve with its 20 cm gate, as it was before the flow path: the
# baseline of the default flow path). hair-eval scores every result against the truth: strand
# precision, recall and F1 against all and against visible true points, mask IoU per view, the
# skull, and the connection analysis. Tables go to stdout and OUT/tables.md; every tool's JSON stays in OUT.
#
#   deploy/measure-strands.sh [--out DIR] [--rig-seeds "1 2"] [--styles "straight wavy curly"]
#       [--strands 30000] [--calibrations DIR] [--skip-build]
#
# --calibrations DIR: use DIR/rig-<seed>/calibrated.yaml where it exists (deploy/measure-calibration-
# fusion.sh leaves them there) instead of rendering and calibrating again. Needs jq.
set -euo pipefail
cd "$(dirname "$0")/.."

out=measure-strands-out
seeds="1 2"
styles="straight wavy curly"
strands=30000
calibrations=""
build=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --rig-seeds) seeds=$2; shift 2 ;;
    --styles) styles=$2; shift 2 ;;
    --strands) strands=$2; shift 2 ;;
    --calibrations) calibrations=$2; shift 2 ;;
    --skip-build) build=0; shift ;;
    *) echo "measure-strands: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
command -v jq > /dev/null || { echo "measure-strands: needs jq (apt-get install jq)" >&2; exit 2; }
if [[ $build == 1 ]]; then
  [[ -f build/build.ninja ]] || cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
  cmake --build build --target hair-sim hair-calibrate hair-eval hair-fuse hair-strands -j "${HAIR_JOBS:-$(nproc)}"
fi
bin=./build/server/tools
mkdir -p "$out"
tables="$out/tables.md"
: > "$tables"
emit() { echo "$*" | tee -a "$tables"; }
r3() { jq -r "$1 | . * 1000 | round / 1000" "$2"; }

for seed in $seeds; do
  rig="$out/rig-$seed/calibrated.yaml"
  if [[ -n "$calibrations" && -f "$calibrations/rig-$seed/calibrated.yaml" ]]; then
    mkdir -p "$out/rig-$seed"
    cp "$calibrations/rig-$seed/calibrated.yaml" "$rig"
  elif [[ ! -f "$rig" ]]; then
    echo "== rig seed $seed: calibration sessions and hair-calibrate rig" >&2
    mkdir -p "$out/rig-$seed"
    $bin/hair-sim --out "$out/rig-$seed/calib" --calibration --pair-poses 4 --intrinsic-poses 4 --rig-seed "$seed" --seed 1 --no-contact-sheet \
      --json > "$out/rig-$seed/hair-sim-calibration.json"
    $bin/hair-calibrate --json rig --sessions "$out/rig-$seed/calib/sessions" --out "$rig" > "$out/rig-$seed/hair-calibrate.json"
  fi
  for style in $styles; do
    d="$out/$style-$seed"
    if [[ ! -f "$d/done-sim" ]]; then
      rm -rf "$d"
      mkdir -p "$d"
      echo "== $style, seed $seed: hair-sim, hair-fuse" >&2
      $bin/hair-sim --out "$d/sim" --style "$style" --strands "$strands" --seed "$seed" --rig-seed "$seed" --no-contact-sheet --json > "$d/hair-sim.json"
      session=$(jq -r '.sessions[0].session' "$d/hair-sim.json")
      $bin/hair-fuse --json session --session "$session" --calibration "$rig" --out "$d/fused" > "$d/fuse.json"
      touch "$d/done-sim"
    fi
    session=$(jq -r '.sessions[0].session' "$d/hair-sim.json")
    truth="$d/sim/truth/$(basename "$session")"
    cal="$d/fused/rig-fused.yaml"
    echo "== $style, seed $seed: hair-strands run (auto, thesis segmentation, manual)" >&2
    $bin/hair-eval --json annotate --truth "$truth" --calibration "$d/sim/truth/rig.yaml" --out "$d/annotations.json" --seed "$seed" > "$d/annotate.json" || true
    $bin/hair-strands --json run --session "$session" --calibration "$cal" --fused "$d/fused" --out "$d/auto" > "$d/run-auto.json"
    $bin/hair-strands --json run --session "$session" --calibration "$cal" --fused "$d/fused" --out "$d/thesis" --segmentation thesis > "$d/run-thesis.json"
    $bin/hair-strands --json run --session "$session" --calibration "$cal" --fused "$d/fused" --out "$d/manual" --annotations "$d/annotations.json" \
      > "$d/run-manual.json"
    $bin/hair-strands --json run --session "$session" --calibration "$cal" --fused "$d/fused" --out "$d/auto-curve" --root-path curve --root-max-extension-mm 200 \
      > "$d/run-auto-curve.json"
    for m in auto manual auto-curve; do
      $bin/hair-eval --json strands --estimate "$d/$m/strands.hair" --visible "$truth" --calibration "$cal" > "$d/strands-$m.json"
      # The same strands without their roots' extrapolated extension onto the scalp (strands.json's extrapolated_root_m).
      $bin/hair-eval --json strands --estimate "$d/$m/strands.json" --observed-only --visible "$truth" --calibration "$cal" > "$d/strands-$m-observed.json"
      $bin/hair-eval --json roots --estimate "$d/$m/strands.json" --truth "$truth" --calibration "$cal" > "$d/roots-$m.json"
    done
    $bin/hair-eval --json skull --skull "$d/auto/skull.json" --truth "$truth" --calibration "$cal" > "$d/skull.json"
    $bin/hair-eval --json connections --reconstruction "$d/auto" --truth "$truth" --calibration "$cal" > "$d/connections.json"
    for n in 1 2 3 4; do
      for m in auto thesis; do
        $bin/hair-eval --json mask --mask "$d/$m/mask-$n.png" --truth "$truth/station-$n/hair_mask_dslr.png" > "$d/mask-$m-$n.json"
      done
    done
  done
done

emit "### Strands against the truth (hair-eval strands --visible; P / R / F1)"
emit ""
emit "| style | seed | path | strands | P 2 mm, 20° | P 4 mm, 40° | R 4 mm (all) | F1 4 mm (all) | R 4 mm (visible) | F1 4 mm (visible) | P 2 mm (visible) | R 2 mm (visible) | roots extended / dropped, median extension mm |"
emit "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  for style in $styles; do
    d="$out/$style-$seed"
    for m in auto auto-curve manual; do
      f="$d/strands-$m.json"
      emit "| $style | $seed | $m | $(jq -r '.estimate_strands' "$f") | $(r3 '.all.scores[0].precision' "$f") | $(r3 '.all.scores[2].precision' "$f") | $(r3 '.all.scores[2].recall' "$f") | $(r3 '.all.scores[2].f1' "$f") | $(r3 '.visible.scores[2].recall' "$f") | $(r3 '.visible.scores[2].f1' "$f") | $(r3 '.visible.scores[0].precision' "$f") | $(r3 '.visible.scores[0].recall' "$f") | $(jq -r '.roots | "\(.extended) / \(.dropped), \(.median_extension_m * 1000 | round)"' "$d/run-$m.json") |"
    done
  done
done
emit ""
emit "### The same, observed points only (hair-eval strands --observed-only: without each root's extension onto the scalp); roots within 2 mm of the true scalp ellipsoid"
emit ""
emit "| style | seed | path | P 2 mm, 20° | P 4 mm, 40° | R 4 mm (all) | R 4 mm (visible) | F1 4 mm (visible) | roots within 2 mm |"
emit "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  for style in $styles; do
    d="$out/$style-$seed"
    for m in auto auto-curve manual; do
      f="$d/strands-$m-observed.json"
      emit "| $style | $seed | $m | $(r3 '.all.scores[0].precision' "$f") | $(r3 '.all.scores[2].precision' "$f") | $(r3 '.all.scores[2].recall' "$f") | $(r3 '.visible.scores[2].recall' "$f") | $(r3 '.visible.scores[2].f1' "$f") | $(r3 '.on_scalp_share' "$d/roots-$m.json") |"
    done
  done
done
emit ""
emit "### Segmentation IoU per view (hair-eval mask; default / thesis §4.1)"
emit ""
emit "| style | seed | station 1 | station 2 | station 3 | station 4 |"
emit "| --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  for style in $styles; do
    d="$out/$style-$seed"
    row="| $style | $seed |"
    for n in 1 2 3 4; do row="$row $(r3 .iou "$d/mask-auto-$n.json") / $(r3 .iou "$d/mask-thesis-$n.json") |"; done
    emit "$row"
  done
done
emit ""
emit "### Skull (hair-eval skull; centre error / radius error, mm) and connection analysis (hair-eval connections)"
emit ""
emit "| style | seed | thesis (4.1)-(4.4) | robust sphere | robust ellipsoid (the scalp) | connections made | right | should be made | missed |"
emit "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  for style in $styles; do
    d="$out/$style-$seed"
    f="$d/skull.json"
    c="$d/connections.json"
    emit "| $style | $seed | $(jq -r '.thesis.centre_error_mm*10|round/10' "$f") / $(jq -r '.thesis.radius_error_mm*10|round/10' "$f") | $(jq -r '.robust.centre_error_mm*10|round/10' "$f") / $(jq -r '.robust.radius_error_mm*10|round/10' "$f") | $(jq -r '(.ellipsoid // .scalp).centre_error_mm*10|round/10' "$f") / $(jq -r '(.ellipsoid // .scalp).radius_error_mm*10|round/10' "$f") | $(jq -r .made "$c") | $(r3 .right_share "$c") | $(jq -r .should "$c") | $(r3 .missed_share "$c") |"
  done
done
emit ""
first="$out/$(echo "$styles" | awk '{print $1}')-$(echo "$seeds" | awk '{print $1}')"
emit "### Tables 3-6 of one session ($first, automatic strands)"
emit ""
emit "| station | T3: hair pixels | T3: hair points | T3: cloud points | T4: 2D strands / points | T4: 3D strands / points | fallback points | T5: before -> after connection | T6: strands / points from 1, 1/2, 1/3, 1/4 of the cloud |"
emit "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
jq -r '.views[] | "| \(.station) | \(.table3.hair_pixels) | \(.table3.hair_points) | \(.table3.cloud_points) | \(.table4.strands_2d) / \(.table4.points_2d) | \(.table4.strands_3d) / \(.table4.points_3d) | \(.table4.fallback_points) | \(.table5.before) -> \(.table5.after) | \([.table6[] | "\(.strands) / \(.points)"] | join(", ")) |"' \
  "$first/run-auto.json" | tee -a "$tables"
emit ""
emit "Strand stage wall time per session (hair-strands run, auto): $(for seed in $seeds; do for style in $styles; do printf '%s ' "$(jq -r '.time_s*10|round/10' "$out/$style-$seed/run-auto.json")"; done; done)s"
echo "tables: $tables"
