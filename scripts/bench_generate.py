"""Benchmark sim-generate end to end: frames/s, start-up, bytes per frame, worker memory.

Runs the command itself (``sim-generate --objects drill --frames N --workers W --depth-noise
MODEL``, a fresh interpreter, so frames/s includes start-up: imports, catalogue, pool spawn) for
each of --workers (default 1 and 2) and each of --depth-noise (default none; several models are
run one after the other for each worker count, the same scenes for each, and compared with the
first), in fresh folders, and prints a table; writes JSON (--json).

Start-up is measured from outside the command, apart: the imports of ``sim.cli.generate`` in a
fresh interpreter (best of 3, wall and CPU seconds), and --startup-runs runs of 2 frames on 2
workers, each timed from its launch to its first frame (the first count above 0 on its
progress bar: imports, catalogue, the pool's spawn, each worker's catalogue, renderer and
OpenGL context, then one scene and its first frame; the bar hears of frames every 0.2 s) and
to its exit, with the CPU seconds of the command and its workers, which other load on the
machine hardly changes; the run with the earliest first frame is reported. Each timed run
reports its first frame too. Worker memory is sampled every 0.5 s (resident set of each worker
process, from 5 s after it was first seen, past its imports, to its last sample; workers are
recycled every 8 shards).

    .venv/bin/python scripts/bench_generate.py [--frames 2000] [--workers 1 2] [--keep DIR]
        [--startup-runs 3] [--depth-noise none structured-light edge-dropout]
"""

from __future__ import annotations

import argparse
import json
import re
import resource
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
#: a count above 0 on sim-generate's progress bar ("... | 1/2000 [00:03<...")
FRAMES_DONE = re.compile(rb"\| *([1-9][0-9]*)/[0-9]+ \[")


def timed_run(args: list[str]) -> dict[str, float]:
    """Run sim-generate with ``args``: seconds from its launch to its first frame (read from
    its progress bar) and to its exit (``run_s``), and the CPU seconds of it and its workers
    (``cpu_s``). SystemExit with its last output when it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.Popen([*COMMAND, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    first: list[float] = []
    tail = bytearray()
    while chunk := proc.stderr.read1(4096):
        if not first and FRAMES_DONE.search(bytes(tail[-200:] + chunk)):
            first.append(time.perf_counter() - start)
        tail = (tail + chunk)[-4000:]
    code = proc.wait()
    run_s = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if code != 0 or not first:
        text = tail.decode(errors="replace").replace("\r", "\n").strip().splitlines()
        raise SystemExit(f"bench_generate: sim-generate {' '.join(args)} failed (exit {code}): "
                         + (text[-1] if text else "no output"))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"first_frame_s": first[0], "run_s": run_s, "cpu_s": cpu}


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


def bench(frames: int, workers: int, root: Path, depth_noise: str = "none") -> dict:
    out = root / f"w{workers}-{depth_noise}-{len(list(root.glob(f'w{workers}-{depth_noise}-*')))}"
    stop, samples = threading.Event(), {}
    thread = threading.Thread(target=sample_workers, args=(stop, samples), daemon=True)
    thread.start()
    timed = timed_run(["--frames", str(frames), "--workers", str(workers), "--out", str(out),
                       "--depth-noise", depth_noise])
    stop.set()
    thread.join()
    workers_rss = [r for r in map(warm_rss, samples.values()) if len(r) > 2 and r.max() > 50]
    return {
        "workers": workers, "depth_noise": depth_noise, "frames": frames,
        "wall_s": timed["run_s"],
        "fps": frames / timed["run_s"], "first_frame_s": timed["first_frame_s"],
        "cpu_s": timed["cpu_s"],
        "bytes_per_frame": bytes_per_frame(out, frames),
        "worker_rss_mb": [{"first": float(r[0]), "peak": float(r.max()), "final": float(r[-1])}
                          for r in workers_rss],
    }


def startup(root: Path, runs: int) -> dict:
    """The command's imports in a fresh interpreter (best of 3: wall and CPU seconds), and the
    run of 2 frames on 2 workers, out of ``runs``, with the earliest first frame
    (``timed_run``)."""
    imports, cpu = [], []
    for _ in range(3):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "import time, sim.cli.generate; "
                               "print(time.process_time())"], check=True, capture_output=True,
                              text=True)
        imports.append(time.perf_counter() - start)
        cpu.append(float(done.stdout.split()[-1]))
    two_frame = [timed_run(["--frames", "2", "--frames-per-shard", "1", "--workers", "2",
                            "--out", str(root / f"startup-{i}")]) for i in range(runs)]
    best = min(two_frame, key=lambda r: r["first_frame_s"])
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
    parser.add_argument("--depth-noise", nargs="+", default=["none"], metavar="MODEL",
                        help="depth sensor models to run, each compared with the first "
                             "(default none)")
    args = parser.parse_args()
    if args.startup_runs < 1:
        parser.error(f"--startup-runs: expected at least 1, got {args.startup_runs}")
    root = args.keep or Path(tempfile.mkdtemp(prefix="rotsim-bench-"))
    try:
        start = startup(root, args.startup_runs)
        results = [bench(args.frames, w, root, model) for w in args.workers
                   for model in args.depth_noise]
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    print(f"| workers | --depth-noise | frames/s, start-up included | vs {args.depth_noise[0]} "
          "| CPU ms per frame | 80,000 frames take | first frame (s) | worker RSS warm / peak / "
          "final (MB) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        rss = "; ".join(f"{m['first']:.0f} / {m['peak']:.0f} / {m['final']:.0f}"
                        for m in r["worker_rss_mb"])
        base = next(b for b in results if b["workers"] == r["workers"])
        print(f"| {r['workers']} | {r['depth_noise']} | {r['fps']:.1f} | "
              f"{r['fps'] / base['fps']:.2f} | {1e3 * r['cpu_s'] / r['frames']:.0f} | "
              f"{80000 / r['fps'] / 60:.0f} min | "
              f"{r['first_frame_s']:.2f} | {rss} |")
    b = start["best"]
    print(f"\nstart-up, from launch (best of {args.startup_runs} runs of 2 frames on 2 workers)"
          "\n\n| imports, fresh interpreter | first frame (start-up, a scene and its frame) "
          "| whole 2-frame run | CPU of that run: command and workers |\n|---|---|---|---|")
    print(f"| {start['imports_s']:.2f} s ({start['imports_cpu_s']:.2f} s CPU) | "
          f"**{b['first_frame_s']:.2f} s** | {b['run_s']:.2f} s | {b['cpu_s']:.2f} s |")
    print("\n| stored | KB per frame |\n|---|---|")
    for k, v in results[-1]["bytes_per_frame"].items():
        print(f"| {k} | {v / 1e3:.1f} |")
    with open(args.json, "w") as fh:
        json.dump({"startup": start, "runs": results}, fh, indent=1)


if __name__ == "__main__":
    main()
