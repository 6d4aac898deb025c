"""The structured-light model's edge parameters against the real frames: scripts/bench_realism.py
run with each setting of ``near_px``, ``edge_px`` and ``outline_px`` (``--set``), and its
missing-depth IoU and median band width printed as a table, best IoU first.

    .venv/bin/python -m studies.12_sensor_fit.sweep [--seeds 1]
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GRID = {"near_px": (0, 4, 6, 8, 10), "edge_px": (1, 3), "outline_px": (2, 3)}


def score(settings: dict[str, int], seeds: int, folder: Path) -> dict:
    """bench_realism's result for structured-light with ``settings``."""
    out = folder / "realism.json"
    command = [sys.executable, str(ROOT / "scripts/bench_realism.py"), "--seeds", str(seeds),
               "--json", str(out)]
    for key, value in settings.items():
        command += ["--set", f"{key}={value}"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=1, help="noise draws per frame")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for values in itertools.product(*GRID.values()):
            settings = dict(zip(GRID, values))
            result = score(settings, args.seeds, Path(tmp))
            sl, real = result["structured-light"], result["real"]
            rows.append((sl["missing_iou"], settings, sl["median_band_px"] / real["median_band_px"],
                         result["goals"]["iou_ratio_new_over_old"]))
    print("| " + " | ".join(GRID) + " | missing IoU | vs edge-dropout | band width / real |")
    print("|---|---|---|---|---|---|")
    for iou, settings, width, ratio in sorted(rows, key=lambda r: -r[0]):
        print("| " + " | ".join(str(v) for v in settings.values())
              + f" | {iou:.3f} | {ratio:.2f} | {width:.2f} |")


if __name__ == "__main__":
    main()
