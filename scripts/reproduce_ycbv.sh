#!/usr/bin/env bash
# Both YCB-Video protocols for the paper's objects (docs/reproduce.md):
#   (a) the paper's: train on YCB-Video's training frames plus data_syn, test on the keyframes
#       with ground-truth and with PoseCNN segmentation and translation;
#   (b) ours: train on synthetic data generated with YCB-Video's own models, same tests.
#   (c) with PRETRAINED=1, only the shipped weights (weights/README.md; the clamp's with either
#       loss), nothing trained: each
#       YCB-Video model registered to its built-in (sim-assets register), then the same tests
#       with --registration moving YCB-Video's poses into the built-in frame.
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

declare -A YCB_NAME=([banana]=011_banana [drill]=035_power_drill [clamp]=052_extra_large_clamp
                     [pitcher]=019_pitcher_base)
if [ "${PRETRAINED:-0}" = 1 ]; then
  for object in $OBJECTS; do
    models=(); for arch in $ARCHS; do  # the clamp's symmetric-loss models too
      for sym in "" -sym; do
        [ -f "weights/${arch}_$object${sym/-/_}.pt" ] && models+=(--pretrained "$arch:$object$sym")
      done
    done
    [ ${#models[@]} -gt 0 ] || { echo "reproduce: no shipped weights for $object"; continue; }
    reg="$OUT/registered/$object/${YCB_NAME[$object]}/registration.json"
    [ -f "$reg" ] || $BIN/sim-assets --assets "$ROOT/models" register "$object" \
      --out "$OUT/registered/$object"
    for seg in gt posecnn; do
      $BIN/eval-run "${models[@]}" --ycbv "$ROOT" --list keyframe --posecnn-results "$POSECNN" \
        --segmentation $seg --translation $seg --registration "$reg" --object "$object" \
        --out "$OUT/reports/pretrained_${object}_$seg"
    done
  done
  echo "reproduce: reports in $OUT/reports/pretrained_<object>_{gt,posecnn}/report.md"
  exit 0
fi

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
