#!/usr/bin/env bash
# PN drill models trained on structured-light depth, with Table 1's recipe (20,000 frames of
# seed 0, 15 epochs): one on the built-in drill, one on the real scan of
# tests/data/ycb_sample registered to it; then the scores of these and of the shipped PN and DG
# drill models on 2,000 held-out structured-light frames (seed 1) and on the real drill of
# tests/data/real_frames (sim-annotate's BOP dataset, the scan's poses moved into the built-in
# frame by its registration) and on its synthetic twins (studies/14_real_drill/twin.py), and of
# the shipped banana models on its real banana. Resumable: rerun it and every step continues where it stopped.
# Hours of CPU: run it in the background, e.g.
#   setsid nohup bash studies/14_real_drill/sensor_models.sh /work/sensor > sensor.log 2>&1 &
# (studies/14_real_drill/README.md). The real instances are scored under eval-run's test-point
# seeds 0-4 (reports/real_drill_seedS, reports/real_banana_seedS).
# Sizes: FRAMES, TEST_FRAMES, EPOCHS.
set -uo pipefail
REPO=$(cd "$(dirname "$0")/../.." && pwd)
WORK=${1:-sensor_out}
FRAMES=${FRAMES:-20000}
TEST_FRAMES=${TEST_FRAMES:-2000}
EPOCHS=${EPOCHS:-15}
BIN=$REPO/.venv/bin
NOISE=(--depth-noise structured-light)
REAL=$REPO/tests/data/real_frames
mkdir -p "$WORK" && cd "$WORK" || exit 2

source "$REPO/scripts/run_steps.sh"

declare -A SCAN=([drill]=035_power_drill [banana]=011_banana)
for obj in drill banana; do
  [ -f "data/scans/$obj/${SCAN[$obj]}/registration.json" ] || $BIN/sim-assets \
    --assets "$REPO/tests/data/ycb_sample/models" register "$obj" --out "data/scans/$obj" \
    || echo "FAILED register $obj"
done
scan=data/scans/drill/035_power_drill/registration.json
[ -f data/real_bop/annotation.json ] || $BIN/sim-annotate --frames "$REAL" \
  --assets "$REPO/tests/data/ycb_sample/models" --boxes "$REAL/boxes.json" \
  --objects drill,banana --out data/real_bop || echo "FAILED sim-annotate"
data data/drill_sl_test --objects drill --frames "$TEST_FRAMES" --seed 1 "${NOISE[@]}"
data data/drill_sl_train --objects drill --frames "$FRAMES" --seed 0 "${NOISE[@]}"
train pn drill data/drill_sl_train runs/pn_drill_sl "$EPOCHS"
data data/drill_scan_sl_train --assets data/scans/drill --objects drill --frames "$FRAMES" \
  --seed 0 "${NOISE[@]}"
train pn drill data/drill_scan_sl_train runs/pn_drill_scan_sl "$EPOCHS"

models=(--pretrained pn:drill --pretrained dg:drill)
for run in runs/pn_drill_sl runs/pn_drill_scan_sl; do
  [ -f "$run/DONE" ] && models+=(--checkpoint "$run/last.pt")
done
# the registration lets the scan's model be scored on the built-in's scenes (one frame)
$BIN/eval-run "${models[@]}" --data data/drill_sl_test --object drill --registration "$scan" \
  --out reports/drill_sl_test || echo "FAILED report drill_sl_test"
for seed in 0 1 2 3 4; do
  $BIN/eval-run "${models[@]}" --bop data/real_bop --split test --object drill \
    --registration "$scan" --seed "$seed" --out "reports/real_drill_seed$seed" \
    || echo "FAILED report real_drill_seed$seed"
  $BIN/eval-run --pretrained pn:banana --pretrained dg:banana --bop data/real_bop --split test \
    --object banana --registration data/scans/banana/011_banana/registration.json \
    --seed "$seed" --out "reports/real_banana_seed$seed" || echo "FAILED report real_banana_seed$seed"
done
# the real frames' synthetic twins (the scans at their annotated poses, rendered clean and with
# the structured-light model), scored like the real drill
(cd "$REPO" && $BIN/python -m studies.14_real_drill.twin --bop "$OLDPWD/data/real_bop" \
  --out "$OLDPWD/data/twin") || echo "FAILED twin"
for seed in 0 1 2 3 4; do
  for twin in clean structured-light; do
    $BIN/eval-run "${models[@]}" --bop "data/twin/$twin" --split test --object drill \
      --registration "$scan" --seed "$seed" --out "reports/twin_${twin}_drill_seed$seed" \
      || echo "FAILED report twin_${twin}_drill_seed$seed"
  done
done
echo "sensor_models: ALL DONE"
