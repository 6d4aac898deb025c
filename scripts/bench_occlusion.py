"""Benchmark occlusion control: cost per accepted frame at levels 0.0, 0.3 and 0.6 against
uncontrolled generation, in the same run, and how often each level is met.

Each job generates --frames drill frames (default 200, 2 workers) with ``--occlusion
L-tol:L+tol`` (tol 0.025), in fresh folders; the table gives seconds per frame, the ratio to
the uncontrolled job, the fraction of targets within tolerance, mean views tried per frame, and
the share of occluders placed resting vs floating. Writes JSON (--json).

    .venv/bin/python scripts/bench_occlusion.py [--frames 200] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from sim.generate.config import GenerateConfig
from sim.generate.driver import run

LEVELS = (0.0, 0.3, 0.6)
TOLERANCE = 0.025


def job(out: Path, frames: int, workers: int, level: float | None) -> dict:
    band = None if level is None else (max(0.0, level - TOLERANCE), level + TOLERANCE)
    config = GenerateConfig(objects=("035_power_drill",), frames=frames, out=str(out),
                            workers=workers, frames_per_shard=frames // workers,
                            occlusion=band)
    start = time.perf_counter()
    run(config, ["bench_occlusion"])
    seconds = time.perf_counter() - start
    occ, attempts, placed, floating = [], [], 0, 0
    for path in sorted(out.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            t = h5["instances"]
            target = t["is_target"][:]
            occ.append(t["occlusion"][:][target])
            attempts.append(t["attempts"][:][target])
            placed += int(t["placed_occluder"][:].sum())
            floating += int((t["placed_occluder"][:] & t["floating_occluder"][:]).sum())
    occ = np.concatenate(occ)
    within = float(np.mean(np.abs(occ - level) <= TOLERANCE + 1e-6)) if band else float("nan")
    return {"level": level, "frames": frames, "seconds": seconds,
            "s_per_frame": seconds / frames, "within_tolerance": within,
            "mean_views": float(np.concatenate(attempts).mean()),
            "occluders": placed, "floating": floating}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", default="bench_occlusion.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = [job(Path(tmp) / (f"L{lv}" if lv is not None else "free"), args.frames,
                       args.workers, lv) for lv in (None, *LEVELS)]
    base = results[0]["s_per_frame"]
    print(f"{args.frames} drill frames per job, {args.workers} workers, tolerance "
          f"{TOLERANCE}\n")
    print("| level | s/frame | x uncontrolled | within tolerance | views/frame | occluders "
          "(floating) |")
    print("|---|---|---|---|---|---|")
    for r in results:
        level = "uncontrolled" if r["level"] is None else f"{r['level']:.1f}"
        within = "-" if r["level"] is None else f"{r['within_tolerance']:.1%}"
        print(f"| {level} | {r['s_per_frame']:.3f} | {r['s_per_frame'] / base:.2f} | {within} | "
              f"{r['mean_views']:.1f} | {r['occluders']} ({r['floating']}) |")
    with open(args.json, "w") as fh:
        json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
