#!/usr/bin/env bash
# Table 1 on our data, end to end and resumable: rerun it and every dataset and run
# continues where it stopped. Hours of CPU: run it in the background, e.g.
#   setsid nohup bash scripts/table1.sh /work/table1 > table1.log 2>&1 &
# Per object (drill, banana, clamp, pitcher): 20,000 training frames (seed 0) and 2,000 held-out
# frames (seed 1); the drill and banana scans of tests/data/ycb_sample registered to their
# built-ins and 2,000 held-out frames of each scan (seed 1, only --assets differs); PN and DG
# 15 epochs each (the clamp also with the symmetric loss); then scripts/table1_rows.py writes
# docs/results/table1.json, the weights/ files and the tables of docs/results.md and
# weights/README.md, and scripts/plot_table1.py the figure. Sizes: FRAMES, TEST_FRAMES, EPOCHS, OBJECTS.
set -uo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
WORK=${1:-table1_out}
FRAMES=${FRAMES:-20000}
TEST_FRAMES=${TEST_FRAMES:-2000}
EPOCHS=${EPOCHS:-15}
OBJECTS=${OBJECTS:-"drill banana clamp pitcher"}
BIN=$REPO/.venv/bin
declare -A SCAN=([drill]=035_power_drill [banana]=011_banana)
mkdir -p "$WORK" && cd "$WORK" || exit 2

source "$REPO/scripts/run_steps.sh"

for obj in $OBJECTS; do
  data "data/${obj}_train" --objects "$obj" --frames "$FRAMES" --seed 0
  data "data/${obj}_test" --objects "$obj" --frames "$TEST_FRAMES" --seed 1
  if [ -n "${SCAN[$obj]:-}" ]; then
    [ -f "data/scans/$obj/${SCAN[$obj]}/registration.json" ] || \
      $BIN/sim-assets --assets "$REPO/tests/data/ycb_sample/models" register "$obj" \
        --out "data/scans/$obj" || echo "FAILED register $obj"
    data "data/${obj}_scan_test" --assets "data/scans/$obj" --objects "$obj" \
      --frames "$TEST_FRAMES" --seed 1
  fi
  for arch in pn dg; do train "$arch" "$obj" "data/${obj}_train" "runs/${arch}_$obj" "$EPOCHS"; done
  if [ "$obj" = clamp ]; then
    for arch in pn dg; do
      train "$arch" clamp data/clamp_train "runs/${arch}_clamp_sym" "$EPOCHS" --loss symmetric
    done
  fi
done
$BIN/python "$REPO/scripts/table1_rows.py" --runs runs --data data --reports reports &&
  $BIN/python "$REPO/scripts/plot_table1.py" "$REPO/docs/results/table1.json" \
  --out "$REPO/docs/img/table1.png"
echo "table1: ALL DONE"
