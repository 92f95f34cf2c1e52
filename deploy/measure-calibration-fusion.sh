#!/usr/bin/env bash
# Measures calibration and fusion on simulated rigs (issue 12, "Re-measured on the new scene"):
#  1. per rig seed, the calibration pipeline as a real rig runs it: hair-sim renders the board
#     sessions (--calibration), hair-calibrate rig solves them, hair-eval calibration scores the
#     result against truth/rig.yaml: per station rotation and translation error after refinement
#     and the loop closure (targets: every station <= 0.2 deg and 2 mm, the loop <= 0.3 deg, 3 mm);
#  2. per rig seed, fusion of one hair session of that rig from the calibrated rig, and again from
#     that rig perturbed by hair-eval perturb-rig (every station but 1 turned 1 deg and moved 1 cm):
#     the refined poses against the truth (target 0.3 deg, 3 mm for the stations the data
#     determines, see fusion.json "observability"), the fused cloud's RMS from the true surface
#     against the calibrated rig's (target: within 1.25x), and the drift warnings fusion gives.
# Tables go to stdout and OUT/tables.md; every tool's JSON stays in OUT/rig-<seed>/.
#
#   deploy/measure-calibration-fusion.sh [--out DIR] [--rig-seeds "20261213 1 2"] [--pair-poses 4]
#       [--intrinsic-poses 4] [--strands 5000] [--style wavy] [--no-dslr] [--skip-build]   # HAIR_JOBS=1: build on one core
#       [--scene "--head tests/data/head/generic_neutral_mesh.obj"]   # extra hair-sim arguments of the hair scene
#
# Needs jq (Debian jq). Re-running with the same --out reuses sessions already rendered.
set -euo pipefail
cd "$(dirname "$0")/.."

out=measure-out
seeds="20261213 1 2"
pair_poses=4
intrinsic_poses=4
strands=5000
style=wavy
dslr=""
scene=""
build=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --rig-seeds) seeds=$2; shift 2 ;;
    --pair-poses) pair_poses=$2; shift 2 ;;
    --intrinsic-poses) intrinsic_poses=$2; shift 2 ;;
    --strands) strands=$2; shift 2 ;;
    --style) style=$2; shift 2 ;;
    --no-dslr) dslr="--no-dslr"; shift ;;
    --scene) scene=$2; shift 2 ;;
    --skip-build) build=0; shift ;;
    *) echo "measure-calibration-fusion: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
command -v jq > /dev/null || { echo "measure-calibration-fusion: needs jq (apt-get install jq)" >&2; exit 2; }
if [[ $build == 1 ]]; then
  [[ -f build/build.ninja ]] || cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
  cmake --build build --target hair-sim hair-calibrate hair-eval hair-fuse -j "${HAIR_JOBS:-$(nproc)}"
fi
bin=./build/server/tools
mkdir -p "$out"
tables="$out/tables.md"
: > "$tables"
emit() { echo "$*" | tee -a "$tables"; }

# Calibration, per seed.
for seed in $seeds; do
  d="$out/rig-$seed"
  mkdir -p "$d"
  if [[ ! -f "$d/calib/done" ]]; then
    rm -rf "$d/calib"
    echo "== rig seed $seed: rendering the calibration sessions" >&2
    $bin/hair-sim --out "$d/calib" --calibration --pair-poses "$pair_poses" --intrinsic-poses "$intrinsic_poses" --rig-seed "$seed" \
      --seed 1 $dslr --no-contact-sheet --json > "$d/hair-sim-calibration.json"
    touch "$d/calib/done"
  fi
  echo "== rig seed $seed: hair-calibrate rig" >&2
  $bin/hair-calibrate --json rig --sessions "$d/calib/sessions" --out "$d/calibrated.yaml" > "$d/hair-calibrate.json" || true
  [[ -f "$d/calibrated.yaml" ]] || { echo "rig seed $seed: hair-calibrate wrote no rig (see $d/hair-calibrate.json)" >&2; exit 1; }
  $bin/hair-eval --json calibration --estimate "$d/calibrated.yaml" --truth "$d/calib/truth/rig.yaml" > "$d/eval-calibration.json"
done

emit "### Calibration after refinement (hair-calibrate rig; hair-eval calibration against truth/rig.yaml)"
emit ""
emit "Boards: $pair_poses per adjacent pair, $intrinsic_poses per station; ${dslr:-with DSLR stills}. Targets: station <= 0.2 deg and 2 mm, loop <= 0.3 deg and 3 mm."
emit ""
emit "| rig seed | station | rotation error deg | translation error mm | within target |"
emit "| --- | --- | --- | --- | --- |"
for seed in $seeds; do
  j="$out/rig-$seed/eval-calibration.json"
  jq -r --arg s "$seed" '.stations[] | "| \($s) | \(.station) | \(.rotation_error_deg * 1000 | round / 1000) | \(.translation_error_mm * 100 | round / 100) | \(if .rotation_error_deg <= 0.2 and .translation_error_mm <= 2 then "yes" else "NO" end) |"' "$j" | tee -a "$tables"
  jq -r --arg s "$seed" '"| \($s) | loop | \(.loop_closure_rotation_deg * 1000 | round / 1000) | \(.loop_closure_translation_mm * 100 | round / 100) | \(if .loop_closure_rotation_deg <= 0.3 and .loop_closure_translation_mm <= 3 then "yes" else "NO" end) |"' "$j" | tee -a "$tables"
done
emit ""

# Fusion from the calibrated rig and from it perturbed, per seed.
for seed in $seeds; do
  d="$out/rig-$seed"
  if [[ ! -f "$d/hair/done" ]]; then
    rm -rf "$d/hair"
    echo "== rig seed $seed: rendering a hair session" >&2
    $bin/hair-sim --out "$d/hair" --style "$style" --strands "$strands" --seed 1 --rig-seed "$seed" $dslr --no-contact-sheet $scene --json \
      > "$d/hair-sim-hair.json"
    touch "$d/hair/done"
  fi
  session=$(ls -d "$d"/hair/sessions/*/ | head -n 1)
  truth="$d/hair/truth/$(basename "$session")"
  $bin/hair-eval --json perturb-rig --rig "$d/calibrated.yaml" --out "$d/perturbed.yaml" --rotation-deg 1 --translation-mm 10 --seed 1 > "$d/perturb.json"
  for rig in calibrated perturbed; do
    echo "== rig seed $seed: hair-fuse from the $rig rig" >&2
    $bin/hair-fuse --json session --session "$session" --calibration "$d/$rig.yaml" --out "$d/fuse-$rig" $dslr > "$d/fuse-$rig.json"
    $bin/hair-eval --json cloud --cloud "$d/fuse-$rig/fused.ply" --truth "$truth" --calibration "$d/fuse-$rig/rig-fused.yaml" > "$d/cloud-$rig.json"
    $bin/hair-eval --json calibration --estimate "$d/fuse-$rig/rig-fused.yaml" --truth "$d/calib/truth/rig.yaml" > "$d/poses-$rig-vs-truth.json"
    $bin/hair-eval --json calibration --estimate "$d/fuse-$rig/rig-fused.yaml" --truth "$d/calibrated.yaml" > "$d/poses-$rig-vs-calibrated.json"
  done
done

emit "### Fusion from the calibrated rig perturbed by 1 deg and 1 cm (hair-eval perturb-rig; station 1 is the reference)"
emit ""
emit "Determined: every eigenvalue of the station's registration information (its ring pairs' ICP J^T J, a twist about its points' centroid, rotation in metres at their RMS radius) is at least the threshold share of the largest (hair-fuse --determined-ratio, default 0.05). Targets for determined stations: 0.3 deg and 3 mm from the truth."
emit ""
emit "| rig seed | station | perturbed start vs truth deg / mm | refined vs truth deg / mm | from the calibrated rig: refined vs truth deg / mm | smallest information / largest | weakest direction | determined | within 0.3 deg, 3 mm | drift warning (perturbed / calibrated) |"
emit "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  d="$out/rig-$seed"
  $bin/hair-eval --json calibration --estimate "$d/perturbed.yaml" --truth "$d/calib/truth/rig.yaml" > "$d/poses-start-vs-truth.json"
  jq -r -n --arg s "$seed" \
    --slurpfile start "$d/poses-start-vs-truth.json" --slurpfile ref "$d/poses-perturbed-vs-truth.json" \
    --slurpfile cal "$d/poses-calibrated-vs-truth.json" --slurpfile fp "$d/fuse-perturbed.json" --slurpfile fc "$d/fuse-calibrated.json" '
    def r3: . * 1000 | round / 1000;
    def r2: . * 100 | round / 100;
    def e($x; $id): ($x.stations[] | select(.station == $id)) as $e | "\($e.rotation_error_deg | r3) / \($e.translation_error_mm | r2)";
    $fp[0].stations[] as $st | $st.station as $id |
    ($ref[0].stations[] | select(.station == $id)) as $re |
    ($fc[0].stations[] | select(.station == $id)) as $cs |
    "| \($s) | \($id) | \(e($start[0]; $id)) | \(e($ref[0]; $id)) | \(e($cal[0]; $id)) | " +
    (if $st.observability == null then "- | - | - | " else
      "\($st.observability.min_eigen_ratio * 100000 | round / 100000) | \($st.observability.weakest_direction) | \(if $id == 1 then "reference" elif $st.observability.determined then "yes" else "no" end) | " end) +
    "\(if $id == 1 then "-" elif ($re.rotation_error_deg <= 0.3 and $re.translation_error_mm <= 3) then "yes" else "NO" end) | " +
    "\(if $st.drift == null then "-" elif $st.drift.warning then "YES (\($st.drift.refined_vs_given_deg | r2) deg, \($st.drift.refined_vs_given_mm | r2) mm)" else "no" end) / " +
    "\(if $cs.drift == null then "-" elif $cs.drift.warning then "YES (\($cs.drift.refined_vs_given_deg | r2) deg, \($cs.drift.refined_vs_given_mm | r2) mm)" else "no" end) |"' \
    | tee -a "$tables"
done
emit ""
emit "| rig seed | fused RMS from the calibrated rig mm | from the perturbed rig mm | ratio (target <= 1.25) | perturbed: decision | drift warnings (perturbed) | drift warnings (calibrated) |"
emit "| --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  d="$out/rig-$seed"
  jq -r -n --arg s "$seed" --slurpfile c "$d/cloud-calibrated.json" --slurpfile p "$d/cloud-perturbed.json" \
    --slurpfile fp "$d/fuse-perturbed.json" --slurpfile fc "$d/fuse-calibrated.json" '
    ($p[0].rms_mm / $c[0].rms_mm) as $ratio |
    "| \($s) | \($c[0].rms_mm * 1000 | round / 1000) | \($p[0].rms_mm * 1000 | round / 1000) | \($ratio * 1000 | round / 1000)\(if $ratio <= 1.25 then "" else " NO" end) | \($fp[0].decision | split(":")[0]) | \($fp[0].drift_warnings | length) | \($fc[0].drift_warnings | length) |"' \
    | tee -a "$tables"
done
echo >&2
echo "tables: $tables; per-seed JSON in $out/rig-<seed>/" >&2
