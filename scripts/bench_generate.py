"""Benchmark sim-generate end to end: frames/s, bytes per frame per modality, worker memory.

Runs the same job (default 2,000 frames of drill scenes, all modalities) at --workers 1 and
--workers 2, in fresh folders, and prints a table; writes JSON (--json). Worker memory is
sampled every 0.5 s from the driver (resident set of each worker process, from 5 s after it
was first seen, past its imports, to its last sample; workers are recycled every 8 shards).

    .venv/bin/python scripts/bench_generate.py [--frames 2000] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import psutil

from sim.config import GenerateConfig
from sim.driver import run


def sample_workers(stop: threading.Event, samples: dict[int, list[tuple[float, int]]]) -> None:
    me = psutil.Process()
    while not stop.is_set():
        for child in me.children(recursive=True):
            try:
                samples.setdefault(child.pid, []).append((time.time(), child.memory_info().rss))
            except psutil.Error:
                pass
        time.sleep(0.5)


def warm_rss(samples: list[tuple[float, int]]) -> np.ndarray:
    """RSS samples (MB) from 5 s after the process was first seen."""
    t0 = samples[0][0]
    return np.array([rss for t, rss in samples if t - t0 >= 5.0]) / 1e6


def bytes_per_frame(out: Path, frames: int) -> dict[str, float]:
    sizes: dict[str, float] = {}
    targets = 0
    for path in out.glob("shard-*.h5"):
        with h5py.File(path, "r") as h5:
            for name in ("rgb", "depth", "instance"):
                if name in h5:
                    sizes[name] = sizes.get(name, 0) + h5[name].id.get_storage_size()
            table = h5["instances"]
            targets += int(table["is_target"][:].sum())
            rest = sum(table[k].id.get_storage_size() for k in table if k != "points")
            sizes["instance table"] = sizes.get("instance table", 0) + rest
            sizes["points"] = sizes.get("points", 0) + table["points"].id.get_storage_size()
    per = {k: v / frames for k, v in sizes.items()}
    per["points per target"] = sizes["points"] / max(1, targets)
    return per


def bench(frames: int, workers: int, root: Path) -> dict:
    config = GenerateConfig(objects=("035_power_drill",), frames=frames, workers=workers,
                            out=str(root / f"w{workers}"))
    stop, samples = threading.Event(), {}
    thread = threading.Thread(target=sample_workers, args=(stop, samples), daemon=True)
    thread.start()
    start = time.perf_counter()
    run(config, ["bench_generate"])
    wall = time.perf_counter() - start
    stop.set()
    thread.join()
    workers_rss = [r for r in map(warm_rss, samples.values()) if len(r) > 2 and r.max() > 50]
    return {
        "workers": workers, "frames": frames, "wall_s": wall, "fps": frames / wall,
        "bytes_per_frame": bytes_per_frame(Path(config.out), frames),
        "worker_rss_mb": [{"first": float(r[0]), "peak": float(r.max()), "final": float(r[-1])}
                          for r in workers_rss],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--json", default="bench_generate.json")
    parser.add_argument("--keep", type=Path, help="keep the datasets in this folder")
    args = parser.parse_args()
    root = args.keep or Path(tempfile.mkdtemp(prefix="rotsim-bench-"))
    try:
        results = [bench(args.frames, w, root) for w in (1, 2)]
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    print("| workers | frames/s | 80,000 frames take | worker RSS warm / peak / final (MB) |")
    print("|---|---|---|---|")
    for r in results:
        rss = "; ".join(f"{m['first']:.0f} / {m['peak']:.0f} / {m['final']:.0f}"
                        for m in r["worker_rss_mb"])
        print(f"| {r['workers']} | {r['fps']:.1f} | {80000 / r['fps'] / 60:.0f} min | {rss} |")
    print("\n| stored | KB per frame |\n|---|---|")
    for k, v in results[-1]["bytes_per_frame"].items():
        print(f"| {k} | {v / 1e3:.1f} |")
    with open(args.json, "w") as fh:
        json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
