"""Benchmark sim-generate end to end: frames/s, start-up, bytes per frame, worker memory.

Runs the command itself (``sim-generate --objects drill --frames N --workers W``, a fresh
interpreter, so frames/s includes start-up: imports, catalogue, pool spawn) for each of
--workers (default 1 and 2), in fresh folders, and prints a table; writes JSON (--json).
Start-up is measured apart: the command's imports alone (best of 3 fresh interpreters: wall
and CPU seconds, the latter hardly affected by other load on the machine), and a
whole 2-frame run with 2 workers (start-up plus one first frame per worker). Worker memory is
sampled every 0.5 s (resident set of each worker process, from 5 s after it was first seen,
past its imports, to its last sample; workers are recycled every 8 shards).

    .venv/bin/python scripts/bench_generate.py [--frames 2000] [--workers 1 2] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import psutil

COMMAND = [sys.executable, "-m", "sim.cli.generate", "--objects", "drill"]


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
    out = root / f"w{workers}"
    stop, samples = threading.Event(), {}
    thread = threading.Thread(target=sample_workers, args=(stop, samples), daemon=True)
    thread.start()
    start = time.perf_counter()
    subprocess.run([*COMMAND, "--frames", str(frames), "--workers", str(workers), "--out",
                    str(out)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    stop.set()
    thread.join()
    workers_rss = [r for r in map(warm_rss, samples.values()) if len(r) > 2 and r.max() > 50]
    return {
        "workers": workers, "frames": frames, "wall_s": wall, "fps": frames / wall,
        "bytes_per_frame": bytes_per_frame(out, frames),
        "worker_rss_mb": [{"first": float(r[0]), "peak": float(r.max()), "final": float(r[-1])}
                          for r in workers_rss],
    }


def startup(root: Path) -> dict:
    """Seconds: the command's imports in a fresh interpreter (best of 3), and a whole run of
    2 frames on 2 workers (one frame each: start-up plus a first scene and view)."""
    imports, cpu = [], []
    for _ in range(3):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "import time, sim.cli.generate; "
                               "print(time.process_time())"], check=True, capture_output=True,
                              text=True)
        imports.append(time.perf_counter() - start)
        cpu.append(float(done.stdout.split()[-1]))
    start = time.perf_counter()
    subprocess.run([*COMMAND, "--frames", "2", "--frames-per-shard", "1", "--workers", "2",
                    "--out", str(root / "startup")], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return {"imports_s": min(imports), "imports_cpu_s": min(cpu),
            "two_frame_run_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--json", default="bench_generate.json")
    parser.add_argument("--keep", type=Path, help="keep the datasets in this folder")
    args = parser.parse_args()
    root = args.keep or Path(tempfile.mkdtemp(prefix="rotsim-bench-"))
    try:
        start = startup(root)
        results = [bench(args.frames, w, root) for w in args.workers]
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    print("| workers | frames/s | 80,000 frames take | worker RSS warm / peak / final (MB) |")
    print("|---|---|---|---|")
    for r in results:
        rss = "; ".join(f"{m['first']:.0f} / {m['peak']:.0f} / {m['final']:.0f}"
                        for m in r["worker_rss_mb"])
        print(f"| {r['workers']} | {r['fps']:.1f} | {80000 / r['fps'] / 60:.0f} min | {rss} |")
    print(f"\nstart-up: imports {start['imports_s']:.2f} s ({start['imports_cpu_s']:.2f} s of "
          f"CPU); a whole 2-frame run on 2 workers "
          f"{start['two_frame_run_s']:.2f} s")
    print("\n| stored | KB per frame |\n|---|---|")
    for k, v in results[-1]["bytes_per_frame"].items():
        print(f"| {k} | {v / 1e3:.1f} |")
    with open(args.json, "w") as fh:
        json.dump({"startup": start, "runs": results}, fh, indent=1)


if __name__ == "__main__":
    main()
