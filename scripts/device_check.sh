#!/usr/bin/env bash
# One short, prepared check of training on a GPU (docs/learning.md, "Ready for a GPU"):
#   1. scripts/bench_train.py on the device: PN and DG (direct and fused forms), training and
#      inference samples/s on synthetic batches, the device's matmul ceiling, and the data
#      loader's rate on one CPU core;
#   2. learn-train of PN and DG for a few minutes each on a small generated dataset (or DATA),
#      end to end with WORKERS loader processes: the samples/s the loader lets training reach.
# Without a GPU it runs the same steps on the CPU and says so (use TINY=1 for a quick check).
#
#   bash scripts/device_check.sh                       # on the GPU machine, ~5-8 minutes
#   DATA=path/to/dataset bash scripts/device_check.sh  # reuse a dataset (no rendering there)
#   TINY=1 bash scripts/device_check.sh                # a one-minute smoke test on any machine
#
# Settings (environment): OUT (device_check_out), DATA, FRAMES (600), PN_EPOCHS (6),
# DG_EPOCHS (3), WORKERS (4), BATCH (128), PY (.venv/bin/python, else python3).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
[ -x "$PY" ] || PY=$(command -v python3)
BIN=$(dirname "$PY")
OUT=${OUT:-device_check_out}
FRAMES=${FRAMES:-600}
PN_EPOCHS=${PN_EPOCHS:-6}
DG_EPOCHS=${DG_EPOCHS:-3}
WORKERS=${WORKERS:-4}
BATCH=${BATCH:-128}
STEPS=8
SIZE=()
if [ "${TINY:-0}" = 1 ]; then
  FRAMES=40 PN_EPOCHS=1 DG_EPOCHS=1 WORKERS=1 BATCH=16 STEPS=1
  SIZE=(--width 0.25 --points 64)
fi

if ! "$PY" -c "import torch, learn.train" 2>/dev/null; then
  echo "device_check: error: $PY cannot import torch and this project (run bash scripts/setup.sh)" >&2
  exit 2
fi
GPU=$("$PY" -c "import torch; print(torch.cuda.get_device_name(0) if torch.cuda.is_available() else '')")
if [ -n "$GPU" ]; then
  DEVICE=cuda
  echo "device_check: GPU $GPU (torch $("$PY" -c 'import torch; print(torch.__version__)'))"
else
  DEVICE=cpu
  echo "device_check: NO GPU visible to torch ($("$PY" -c 'import torch; print(torch.__version__)')):" \
       "running on the CPU. These are CPU figures, not a GPU check."
fi
mkdir -p "$OUT"

echo "== 1. model speed on $DEVICE (synthetic batches of $BATCH) and the loader on one core"
if [ -z "${DATA:-}" ]; then
  DATA="$OUT/data"
  if [ ! -f "$DATA/manifest.json" ]; then
    "$BIN/sim-generate" --objects drill --frames "$FRAMES" --views-per-scene 5 \
      --frames-per-shard $(( FRAMES / 4 > 0 ? FRAMES / 4 : 1 )) --modalities points \
      --out "$DATA" >/dev/null
  fi
fi
BENCH_POINTS=256
[ "${TINY:-0}" = 1 ] && BENCH_POINTS=64
"$PY" scripts/bench_train.py --device "$DEVICE" --batch-size "$BATCH" --points "$BENCH_POINTS" \
  --steps "$STEPS" --data "$DATA" --json "$OUT/bench_train.json"

echo "== 2. learn-train end to end on $DEVICE ($WORKERS loader workers)"
for spec in "pn $PN_EPOCHS" "dg $DG_EPOCHS"; do
  set -- $spec
  rm -rf "$OUT/runs/$1"
  start=$(date +%s)
  "$BIN/learn-train" --data "$DATA" --object drill --arch "$1" --epochs "$2" \
    --batch-size "$BATCH" --workers "$WORKERS" --device "$DEVICE" "${SIZE[@]}" \
    --out "$OUT/runs/$1" 2>&1 | tail -1
  "$PY" - "$OUT/runs/$1/metrics.csv" "$1" "$(( $(date +%s) - start ))" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
rates = [float(r["samples_per_s"]) for r in rows]
steady = rates[1:] or rates  # epoch 1 includes the workers' start
print(f"device_check: {sys.argv[2]} learn-train {sum(steady) / len(steady):.0f} samples/s "
      f"(epochs after the first; epoch 1: {rates[0]:.0f}), {len(rows)} epochs in {sys.argv[3]} s")
EOF
done
echo "device_check: done on $DEVICE${GPU:+ ($GPU)}; figures in $OUT/bench_train.json and" \
     "$OUT/runs/*/metrics.csv. Put them in docs/learning.md with the card named."
