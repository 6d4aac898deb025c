#!/usr/bin/env bash
# The main job on the built-in assets: list the catalogue and render a turntable of each object.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT=${OUT:-demo_out}
mkdir -p "$OUT/previews"
.venv/bin/sim-assets list | tee "$OUT/assets.md"
for name in $(.venv/bin/python -c "from sim.assets import load_catalog; print(*load_catalog().names)"); do
  .venv/bin/sim-assets show "$name" --out "$OUT/previews/$name.png" >/dev/null
done
echo "demo: catalogue in $OUT/assets.md, turntables in $OUT/previews/"
