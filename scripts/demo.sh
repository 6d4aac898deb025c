#!/usr/bin/env bash
# The main job on the built-in assets: list the catalogue, render a turntable of each object,
# then settle one cluttered scene and render annotated views of it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT=${OUT:-demo_out}
mkdir -p "$OUT/previews"
.venv/bin/sim-assets list | tee "$OUT/assets.md"
for name in $(.venv/bin/python -c "from sim.assets import load_catalog; print(*load_catalog().names)"); do
  .venv/bin/sim-assets show "$name" --out "$OUT/previews/$name.png" >/dev/null
done
.venv/bin/python scripts/demo_scene.py --out "$OUT"
echo "demo: catalogue in $OUT/assets.md, turntables in $OUT/previews/, scene views in $OUT/scene_views.png"
