#!/usr/bin/env bash
# Run a command and sample the resident memory of its whole process tree (the command and every
# worker it spawns) every INTERVAL seconds, for long runs whose memory must stay flat.
#
#   RSS_LOG=run_rss.tsv INTERVAL=20 bash scripts/run_with_rss.sh sim-generate --objects drill ...
#
# RSS_LOG gets one line per sample: unix time, summed RSS in KiB, number of processes. The
# command's own output and exit status pass through; plot with scripts/plot_rss.py.
set -uo pipefail
if [ $# -eq 0 ]; then
  echo "run_with_rss.sh: expected a command to run (e.g. sim-generate ...)" >&2
  exit 2
fi
RSS_LOG=${RSS_LOG:-rss.tsv}
INTERVAL=${INTERVAL:-20}
"$@" &
main=$!
tree() {  # the pids of $1 and all its descendants
  local pid=$1
  echo "$pid"
  for child in $(pgrep -P "$pid"); do tree "$child"; done
}
while kill -0 "$main" 2>/dev/null; do
  pids=$(tree "$main" | paste -sd, -)
  ps -o rss= -p "$pids" 2>/dev/null |
    awk -v t="$(date +%s)" '{s += $1; n++} END {if (n) printf "%s\t%d\t%d\n", t, s, n}' >> "$RSS_LOG"
  sleep "$INTERVAL"
done
wait "$main"
