#!/usr/bin/env bash
# The main job on the built-in assets: the catalogue and its turntables, then a small drill
# dataset generated with sim-generate and inspected with sim-inspect.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT=${OUT:-demo_out}
FRAMES=${FRAMES:-400}
mkdir -p "$OUT/previews"
.venv/bin/sim-assets list | tee "$OUT/assets.md"
for name in $(.venv/bin/python -c "from sim.assets import load_catalog; print(*load_catalog().names)"); do
  .venv/bin/sim-assets show "$name" --out "$OUT/previews/$name.png" >/dev/null
done
.venv/bin/sim-generate --objects drill --frames "$FRAMES" --frames-per-shard 100 --out "$OUT/drill"
.venv/bin/sim-inspect "$OUT/drill"
echo "demo: catalogue in $OUT/assets.md, turntables in $OUT/previews/,"
echo "      dataset in $OUT/drill (format: docs/format.md), its report in $OUT/drill/inspect/"
