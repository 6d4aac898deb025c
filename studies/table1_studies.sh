#!/usr/bin/env bash
# The studies beside Table 1 (studies/07-10), in the WORK folder of scripts/table1.sh (its data/ and
# runs/ are reused), end to end and resumable: rerun it and every dataset, run and report
# continues or is skipped. Hours of CPU: run it in the background, e.g.
#   setsid nohup bash studies/table1_studies.sh /work/table1 > studies.log 2>&1 &
# 1. The occlusion mismatch: PN drill with requested occlusion (resting occluders) mixed into
#    the natural clutter, the plain PN drill, and a control with as many more natural frames,
#    each scored on a sweep and on the test set (studies/07_occlusion_mix/occlusion_gap.py reads them).
# 2. The upper bound of the real-scan rows: PN trained on scenes of the scan, tested on them,
#    beside the built-in's model on the same scenes (registered).
# 3. DG against PN: DG's variants screened at SCREEN_EPOCHS epochs on the drill, beside DG and
#    PN at the same budget (scripts/paired_compare.py compares any two reports case by case,
#    studies/09_dg_against_pn/screen_table.py each variant with DG).
# 4. DG's upper bound on the drill scan.
# 5. The screen's best DG variant trained as long as the table's rows (two seeds), against DG
#    and PN drill (two seeds each).
# 6. The same variant on the table's other objects (the clamp with the symmetric loss), each
#    against the table's DG and PN on the same test set.
# 7. DG's and PN's moderate tails on the pitcher and the banana split into the twist about the
#    object's axis and the swing of it (studies/10_error_tails/axis_twist.py).
# 8. PN at DG's fit: PN pitcher trained 8 and 12 epochs, to end on either side of the training
#    loss DG pitcher ends at after 15, scored on the same test set (scripts/plot_run.py tables
#    the runs' curves).
# Reports go into WORK/reports/{occmix,scan,screen5,confirm,twist,fit} (screen5_lN with SCREEN_LIMIT=N);
# the studies' write-ups (studies/07-10) read them.
set -uo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
WORK=${1:-table1_out}
FRAMES=${FRAMES:-20000}
EPOCHS=${EPOCHS:-15}
OCC_FRAMES=${OCC_FRAMES:-$((FRAMES * 3 / 10))}  # requested-occlusion frames mixed in
SCAN_FRAMES=${SCAN_FRAMES:-$FRAMES}  # training frames of each scan's upper bound
SCREEN_EPOCHS=${SCREEN_EPOCHS:-5}
SCREEN_LIMIT=${SCREEN_LIMIT:-}  # a number: the screen trains on that many first segments only
SCREEN=screen$SCREEN_EPOCHS${SCREEN_LIMIT:+_l$SCREEN_LIMIT}
BIN=${BIN:-$REPO/.venv/bin}  # the tools (another checkout's .venv/bin may be given)
cd "$WORK" || { echo "table1_studies: $WORK: no such folder (run scripts/table1.sh first)"; exit 2; }

source "$REPO/scripts/run_steps.sh"
table_checkpoint() {  # table_checkpoint ARCH OBJECT: scripts/table1.sh's run, or the shipped file
  local ckpt=runs/${1}_$2/last.pt
  [ -f "$ckpt" ] || ckpt=$REPO/weights/${1}_$2.pt
  echo "$ckpt"
}
screen() {  # screen ARCH SUFFIX FLAGS...: a short drill run and its report
  local arch=$1 name=runs/$SCREEN/${1}_drill$2; shift 2
  train "$arch" drill data/drill_train "$name" "$SCREEN_EPOCHS" \
    ${SCREEN_LIMIT:+--limit "$SCREEN_LIMIT"} "$@"
  report "$name/last.pt" data/drill_test drill "reports/${name#runs/}"
}

# 1. the occlusion mismatch
data data/drill_occ --objects drill --frames "$OCC_FRAMES" --seed 2 \
  --occlusion-dist uniform:0.1:0.8
[ -f data/drill_sweep/sweep.json ] || $BIN/sim-sweep --objects drill --levels 0,0.2,0.4,0.6 \
  --frames-per-level 500 --seed 3 --workers 2 --out data/drill_sweep
train pn drill data/drill_train runs/pn_drill_occmix "$EPOCHS" --more-data data/drill_occ
pn_plain=$(table_checkpoint pn drill)
# the control: as many natural frames as the mix adds, so that more data and occlusion part
data data/drill_more --objects drill --frames "$OCC_FRAMES" --seed 4
train pn drill data/drill_train runs/pn_drill_more "$EPOCHS" --more-data data/drill_more
for s in sweep test; do
  report "$pn_plain" "data/drill_$s" drill "reports/occmix/pn_drill_$s"
  for run in pn_drill_more pn_drill_occmix; do
    report "runs/$run/last.pt" "data/drill_$s" drill "reports/occmix/${run}_$s"
  done
done
# 2. the upper bounds: trained on the scan, tested on the scan
for obj in drill banana; do
  data "data/${obj}_scan_train" --assets "data/scans/$obj" --objects "$obj" \
    --frames "$SCAN_FRAMES" --seed 0
  train pn "$obj" "data/${obj}_scan_train" "runs/pn_${obj}_scan" "$EPOCHS"
  report "runs/pn_${obj}_scan/last.pt" "data/${obj}_scan_test" "$obj" \
    "reports/scan/pn_${obj}_scan"
  report "$(table_checkpoint pn "$obj")" "data/${obj}_scan_test" "$obj" \
    "reports/scan/pn_${obj}_builtin" --registration "data/scans/$obj"/*/registration.json
done
# 3. DG's variants: WangYueFt/dgcnn's TensorFlow layers; its k = 20 (the paper: 10); its
#    PyTorch max+avg pooling; the recipe's peak lr halved (it was tuned on PN); no clipping
mkdir -p "runs/$SCREEN"
screen pn ""
screen dg ""
screen dg _tf --dgcnn tensorflow
screen dg _k20 --k 20
screen dg _maxavg --pool max+avg
screen dg _lr1e-3 --lr 0.001
screen dg _noclip --clip-grad 0
screen dg _tf_k20 --dgcnn tensorflow --k 20  # the two best of the screen together
# 4. DG's upper bound on the drill scan
train dg drill data/drill_scan_train runs/dg_drill_scan "$EPOCHS"
report runs/dg_drill_scan/last.pt data/drill_scan_test drill reports/scan/dg_drill_scan
report "$(table_checkpoint dg drill)" data/drill_scan_test drill reports/scan/dg_drill_builtin \
  --registration data/scans/drill/*/registration.json
# 5 and 6. the screen's best (the TensorFlow layers) at the table's budget on each object,
#    beside the table's DG and PN on the same test set (the clamp with the symmetric loss)
for obj in drill pitcher banana clamp; do
  loss=(); sym=""; [ "$obj" = clamp ] && loss=(--loss symmetric) && sym=_sym
  run=dg_$obj${sym}_tf
  train dg "$obj" "data/${obj}_train" "runs/$run" "$EPOCHS" --dgcnn tensorflow "${loss[@]}"
  report "runs/$run/last.pt" "data/${obj}_test" "$obj" "reports/confirm/$run"
  for arch in pn dg; do
    report "$(table_checkpoint "$arch" "$obj$sym")" "data/${obj}_test" "$obj" \
      "reports/confirm/${arch}_$obj$sym"
  done
done
# a second drill seed of each DG layout and of PN: the layers' effect or a run's luck
train dg drill data/drill_train runs/dg_drill_tf_seed1 "$EPOCHS" --dgcnn tensorflow --seed 1
report runs/dg_drill_tf_seed1/last.pt data/drill_test drill reports/confirm/dg_drill_tf_seed1
train dg drill data/drill_train runs/dg_drill_seed1 "$EPOCHS" --seed 1
report runs/dg_drill_seed1/last.pt data/drill_test drill reports/confirm/dg_drill_seed1
train pn drill data/drill_train runs/pn_drill_seed1 "$EPOCHS" --seed 1
report runs/pn_drill_seed1/last.pt data/drill_test drill reports/confirm/pn_drill_seed1
# 7. PN's and DG's moderate tails on the pitcher and the banana: twist about the object's axis
#    or swing of it, at eval-run's point samples (seed 0) and at others (seed 1)
mkdir -p reports/twist
for pair in pitcher:z banana:x; do
  obj=${pair%:*}
  for seed in 0 1; do
    name=reports/twist/${obj}_seed$seed
    [ -f "$name.json" ] || PYTHONPATH="$REPO" $BIN/python -m studies.10_error_tails.axis_twist --object "$obj" \
      --axis "${pair#*:}" --data "data/${obj}_test" --checkpoint "$(table_checkpoint pn "$obj")" \
      --checkpoint "$(table_checkpoint dg "$obj")" --checkpoint "runs/dg_${obj}_tf/last.pt" \
      --seed $seed --json "$name.json" --plot "$name.png" > "$name.md" || echo "FAILED $name"
  done
done
# 8. PN at DG's fit
for epochs in 8 12; do
  train pn pitcher data/pitcher_train "runs/pn_pitcher_e$epochs" "$epochs"
  report "runs/pn_pitcher_e$epochs/last.pt" data/pitcher_test pitcher "reports/fit/pn_pitcher_e$epochs"
done
echo "table1_studies: ALL DONE"
