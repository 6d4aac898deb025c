"""Benchmark sim-generate end to end: frames/s, start-up, bytes per frame, worker memory.

Runs the command itself (``sim-generate --objects drill --frames N --workers W``, a fresh
interpreter, so frames/s includes start-up: imports, catalogue, pool spawn) for each of
--workers (default 1 and 2), in fresh folders, and prints a table; writes JSON (--json).

Start-up is measured apart, from what the command itself records in its manifest
(``startup``, sim/generate/driver.py ``StartupClock``): seconds from its launch to the end of its
imports, to the catalogue, to the pool's start and to every worker of the pool initialised
(imports, catalogue, renderer and OpenGL context): ``startup_s``, the start-up proper, and the
CPU seconds of that path (the driver's until the pool starts plus the slowest worker's until
it is ready), which other load on the machine hardly changes. Taken from --startup-runs runs
of 2 frames on 2 workers (the one with the least ``startup_s``), together with their whole
wall time (start-up plus one first scene and frame per worker), and from each timed run.
Worker memory is sampled every 0.5 s (resident set of each worker process, from 5 s after it
was first seen, past its imports, to its last sample; workers are recycled every 8 shards).

    .venv/bin/python scripts/bench_generate.py [--frames 2000] [--workers 1 2] [--keep DIR]
        [--startup-runs 3]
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
    """RSS samples of the command's own children (its workers; the command, this process's
    child, is left out, and so are exited workers, whose resident set reads 0)."""
    me = psutil.Process()
    while not stop.is_set():
        for child in me.children(recursive=True):
            try:
                rss = child.memory_info().rss
                if child.ppid() != me.pid and rss > 0:
                    samples.setdefault(child.pid, []).append((time.time(), rss))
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
        "startup": manifest_startup(out),
        "bytes_per_frame": bytes_per_frame(out, frames),
        "worker_rss_mb": [{"first": float(r[0]), "peak": float(r.max()), "final": float(r[-1])}
                          for r in workers_rss],
    }


def manifest_startup(out: Path) -> dict[str, float]:
    """The start-up a run recorded in its manifest (seconds; see the module docstring)."""
    return json.loads((out / "manifest.json").read_text())["startup"]


def startup(root: Path, runs: int) -> dict:
    """The command's imports in a fresh interpreter (best of 3: wall and CPU seconds), and the
    run of 2 frames on 2 workers, out of ``runs``, with the least start-up: what its manifest
    recorded and its whole wall time."""
    imports, cpu = [], []
    for _ in range(3):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "import time, sim.cli.generate; "
                               "print(time.process_time())"], check=True, capture_output=True,
                              text=True)
        imports.append(time.perf_counter() - start)
        cpu.append(float(done.stdout.split()[-1]))
    two_frame = []
    for i in range(runs):
        out = root / f"startup-{i}"
        start = time.perf_counter()
        subprocess.run([*COMMAND, "--frames", "2", "--frames-per-shard", "1", "--workers", "2",
                        "--out", str(out)], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        two_frame.append({**manifest_startup(out), "run_s": time.perf_counter() - start})
    best = min(two_frame, key=lambda r: r["startup_s"])
    return {"imports_s": min(imports), "imports_cpu_s": min(cpu), "two_frame_runs": two_frame,
            "best": best}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--json", default="bench_generate.json")
    parser.add_argument("--keep", type=Path, help="keep the datasets in this folder")
    parser.add_argument("--startup-runs", type=int, default=3,
                        help="2-frame runs whose best start-up is reported (default 3)")
    args = parser.parse_args()
    if args.startup_runs < 1:
        parser.error(f"--startup-runs: expected at least 1, got {args.startup_runs}")
    root = args.keep or Path(tempfile.mkdtemp(prefix="rotsim-bench-"))
    try:
        start = startup(root, args.startup_runs)
        results = [bench(args.frames, w, root) for w in args.workers]
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    print("| workers | frames/s | 80,000 frames take | start-up (s) | "
          "worker RSS warm / peak / final (MB) |")
    print("|---|---|---|---|---|")
    for r in results:
        rss = "; ".join(f"{m['first']:.0f} / {m['peak']:.0f} / {m['final']:.0f}"
                        for m in r["worker_rss_mb"])
        print(f"| {r['workers']} | {r['fps']:.1f} | {80000 / r['fps'] / 60:.0f} min | "
              f"{r['startup']['startup_s']:.2f} | {rss} |")
    b = start["best"]
    print(f"\nstart-up, from launch (best of {args.startup_runs} runs of 2 frames on 2 workers)"
          "\n\n| imports | catalogue | pool started | workers ready (start-up) | CPU of that "
          "path: driver + slowest worker | whole 2-frame run |\n|---|---|---|---|---|---|")
    print(f"| {b['imports_s']:.2f} s | {b['catalogue_s']:.2f} s | {b['pool_s']:.2f} s | "
          f"**{b['startup_s']:.2f} s** | {b['driver_cpu_s']:.2f} + {b['worker_cpu_s']:.2f} = "
          f"{b['driver_cpu_s'] + b['worker_cpu_s']:.2f} s | {b['run_s']:.2f} s |")
    print(f"\nimports of sim-generate alone, fresh interpreter (best of 3): "
          f"{start['imports_s']:.2f} s ({start['imports_cpu_s']:.2f} s of CPU)")
    print("\n| stored | KB per frame |\n|---|---|")
    for k, v in results[-1]["bytes_per_frame"].items():
        print(f"| {k} | {v / 1e3:.1f} |")
    with open(args.json, "w") as fh:
        json.dump({"startup": start, "runs": results}, fh, indent=1)


if __name__ == "__main__":
    main()
