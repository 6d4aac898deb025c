# Resumable steps of the long run scripts (scripts/table1.sh, studies/table1_studies.sh), sourced
# by them with BIN set to a .venv/bin: each step is skipped when done and resumed when begun, and
# a failure prints FAILED and lets the next step run.
data() {  # data OUT FLAGS...: a sim-generate dataset, resumed when its folder exists
  local out=$1; shift
  grep -qs '"status": "complete"' "$out/manifest.json" && return 0
  "$BIN/sim-generate" "$@" --workers 2 --out "$out" || echo "FAILED $out"
}
train() {  # train ARCH OBJECT DATA OUT EPOCHS FLAGS...: learn-train, --resume once begun
  local arch=$1 obj=$2 d=$3 out=$4 epochs=$5; shift 5
  [ -f "$out/DONE" ] && return 0
  local resume=(); [ -f "$out/last.pt" ] && resume=(--resume)
  echo "=== $(date -u +%FT%TZ) start $out"
  "$BIN/learn-train" --data "$d" --object "$obj" --arch "$arch" --epochs "$epochs" \
    --out "$out" "${resume[@]}" "$@" && touch "$out/DONE" || echo "FAILED $out"
}
report() {  # report CHECKPOINT DATA OBJECT OUT FLAGS...: eval-run, once
  local ckpt=$1 d=$2 obj=$3 out=$4; shift 4
  [ -f "$out/metrics.json" ] && return 0
  "$BIN/eval-run" --checkpoint "$ckpt" --data "$d" --object "$obj" --out "$out" "$@" \
    || echo "FAILED report $out"
}
