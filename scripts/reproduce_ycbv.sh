#!/usr/bin/env bash
# Both YCB-Video protocols for the paper's objects (docs/reproduce.md):
#   (a) the paper's: train on YCB-Video's training frames plus data_syn, test on the keyframes
#       with ground-truth and with PoseCNN segmentation and translation;
#   (b) ours: train on synthetic data generated with YCB-Video's own models, same tests.
# Usage: bash scripts/reproduce_ycbv.sh YCB_ROOT [OUT] ; sizes via FRAMES, EPOCHS, OBJECTS, ARCHS.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${1:?usage: reproduce_ycbv.sh YCB_ROOT [OUT]}
OUT=${2:-reproduce_out}
FRAMES=${FRAMES:-80000}
EPOCHS=${EPOCHS:-50}
OBJECTS=${OBJECTS:-"banana drill clamp pitcher"}
ARCHS=${ARCHS:-"pn dg"}
POSECNN="$ROOT/results_PoseCNN_RSS2018"
BIN=.venv/bin
bash scripts/setup.sh

for object in $OBJECTS; do
  # (b) synthetic data in YCB-Video's object frames (its models, its camera 1 intrinsics)
  $BIN/sim-generate --objects "$object" --assets "$ROOT/models" --frames "$FRAMES" \
    --out "$OUT/data/$object"
  checkpoints=()
  for arch in $ARCHS; do
    for protocol in paper ours; do
      run="$OUT/runs/${protocol}_${arch}_$object"
      source=(--ycbv "$ROOT" --split train --with-syn --recipe paper)
      [ "$protocol" = ours ] && source=(--data "$OUT/data/$object")
      resume=()
      [ -f "$run/last.pt" ] && resume=(--resume)
      $BIN/learn-train "${source[@]}" --object "$object" --arch "$arch" --epochs "$EPOCHS" \
        --out "$run" "${resume[@]}"
      checkpoints+=(--checkpoint "$run/best.pt")
    done
  done
  # Table 1: the +gt rows, then PoseCNN's segmentation and translation (with PoseCNN itself)
  $BIN/eval-run "${checkpoints[@]}" --ycbv "$ROOT" --list keyframe --posecnn-results "$POSECNN" \
    --segmentation gt --translation gt --object "$object" --out "$OUT/reports/${object}_gt"
  $BIN/eval-run "${checkpoints[@]}" --ycbv "$ROOT" --list keyframe --posecnn-results "$POSECNN" \
    --segmentation posecnn --translation posecnn --object "$object" \
    --out "$OUT/reports/${object}_posecnn"
done
echo "reproduce: reports in $OUT/reports/<object>_{gt,posecnn}/report.md"
