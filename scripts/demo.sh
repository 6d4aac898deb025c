#!/usr/bin/env bash
# The whole loop at small scale on the built-in assets (about 20 minutes on 2 cores):
# the catalogue, a drill training set of 400 scenes, a held-out test set and an occlusion
# sweep (sim-generate, sim-sweep, sim-inspect), PN and DG trained for 25 epochs each with the
# default recipe (learn-train), and both evaluated on the test set and on the sweep (eval-run).
# Sizes can be changed: OUT, TRAIN_FRAMES, TEST_FRAMES, SWEEP_FRAMES, VIEWS_PER_SCENE,
# PN_EPOCHS, DG_EPOCHS.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT=${OUT:-demo_out}
TRAIN_FRAMES=${TRAIN_FRAMES:-2000}
TEST_FRAMES=${TEST_FRAMES:-300}
SWEEP_FRAMES=${SWEEP_FRAMES:-60}
PN_EPOCHS=${PN_EPOCHS:-25}
DG_EPOCHS=${DG_EPOCHS:-25}
VIEWS_PER_SCENE=${VIEWS_PER_SCENE:-5}  # more distinct scenes for the same frames
BIN=.venv/bin
mkdir -p "$OUT/previews"

echo "== catalogue"
$BIN/sim-assets list | tee "$OUT/assets.md"
for name in $($BIN/python -c "from sim.assets import load_catalog; print(*load_catalog().names)"); do
  $BIN/sim-assets show "$name" --out "$OUT/previews/$name.png" >/dev/null
done

echo "== data: training set, held-out test set (another seed), occlusion sweep"
$BIN/sim-generate --objects drill --frames "$TRAIN_FRAMES" --frames-per-shard 200 \
  --views-per-scene "$VIEWS_PER_SCENE" --out "$OUT/drill_train"
$BIN/sim-generate --objects drill --frames "$TEST_FRAMES" --frames-per-shard 150 --seed 1 \
  --views-per-scene "$VIEWS_PER_SCENE" --out "$OUT/drill_test"
$BIN/sim-sweep --objects drill --levels 0,0.2,0.4,0.6 --frames-per-level "$SWEEP_FRAMES" \
  --frames-per-shard 30 --seed 2 --out "$OUT/drill_sweep"
$BIN/sim-inspect "$OUT/drill_train" >/dev/null
$BIN/sim-inspect "$OUT/drill_sweep" >/dev/null

echo "== training: PN and DG (the paper's networks; validation on held-out shards)"
train() {  # arch epochs: rerunning the demo resumes a run instead of refusing its folder
  local resume=()
  [ -f "$OUT/runs/$1/last.pt" ] && resume=(--resume)
  $BIN/learn-train --data "$OUT/drill_train" --object drill --arch "$1" --epochs "$2" \
    --out "$OUT/runs/$1" "${resume[@]}"
}
train pn "$PN_EPOCHS"
train dg "$DG_EPOCHS"

echo "== evaluation: held-out synthetic test set, and the occlusion sweep"
$BIN/eval-run --checkpoint "$OUT/runs/pn/best.pt" --checkpoint "$OUT/runs/dg/best.pt" \
  --data "$OUT/drill_test" --object drill --out "$OUT/report_test"
$BIN/eval-run --checkpoint "$OUT/runs/pn/best.pt" --checkpoint "$OUT/runs/dg/best.pt" \
  --data "$OUT/drill_sweep" --object drill --out "$OUT/report_sweep"

echo "== result: held-out mean rotation error (degrees), low / moderate occlusion, in Table 1's layout"
$BIN/python -m eval.table1 paper "$OUT/report_test/metrics.json"

cat <<DONE

demo: catalogue $OUT/assets.md, turntables $OUT/previews/
      datasets $OUT/drill_train, $OUT/drill_test, $OUT/drill_sweep (format: docs/format.md),
      their reports in <dataset>/inspect/
      runs $OUT/runs/{pn,dg} (metrics.csv, TensorBoard logs in tb/)
      reports $OUT/report_test/report.md and $OUT/report_sweep/report.md
      (tables by occlusion, accuracy_curve.png, error_vs_occlusion.png, overlays_*.png)
DONE
