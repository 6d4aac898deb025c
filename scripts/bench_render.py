"""Benchmark the per-frame path: physics settle, render passes, annotation, compression.

A 10-object scene (one target, nine distractors) at 640x480, llvmpipe with one render thread
per worker (LP_NUM_THREADS=1). Prints a table and writes JSON (--json). Frames per second are
measured for one and for two worker processes in the same run; resident memory is sampled over
--memory-frames frames of one worker.

    .venv/bin/python scripts/bench_render.py [--frames 200] [--views-per-scene 25]
"""

from __future__ import annotations

import argparse
import io
import json
import multiprocessing as mp
import os
import time

os.environ["LP_NUM_THREADS"] = "1"

import numpy as np  # noqa: E402


def run_worker(frames: int, views_per_scene: int, seed: int, memory_every: int = 0) -> dict:
    """Generate ``frames`` frames the way the generator does; returns seconds per stage."""
    import h5py
    import psutil

    from sim.assets import load_catalog
    from sim.camera import Intrinsics, ViewSampler
    from sim.physics import Physics
    from sim.render import Renderer
    from sim.scene import SceneConfig, build_scene
    from sim.views import SceneViews

    catalog = load_catalog()
    config = SceneConfig(distractors=(9, 9))
    rng = np.random.default_rng(seed)
    sampler = ViewSampler()
    stages = {"physics settle": 0.0, "compression": 0.0}
    rss = []
    process = psutil.Process()
    settles = 0
    with Renderer(Intrinsics.ycbv()) as renderer, Physics() as physics:
        views = SceneViews(renderer)
        start = time.perf_counter()
        for f in range(frames):
            if f % views_per_scene == 0:
                t = time.perf_counter()
                views.load(build_scene(catalog, config, rng, physics))
                stages["physics settle"] += time.perf_counter() - t
                settles += 1
            view = views.render(sampler.sample(rng, views.scene.target_centre))
            t = time.perf_counter()
            with h5py.File(io.BytesIO(), "w") as h5:
                for name, arr in (("rgb", view.rgb), ("depth", view.depth),
                                  ("instance", view.instance)):
                    h5.create_dataset(name, data=arr[None], chunks=(1, *arr.shape),
                                      compression="gzip", compression_opts=1, shuffle=True)
            stages["compression"] += time.perf_counter() - t
            if memory_every and f % memory_every == 0:
                rss.append(process.memory_info().rss)
        wall = time.perf_counter() - start
    stages.update(views.timings)
    return {"frames": frames, "wall_s": wall, "stages_s": stages, "settles": settles,
            "rss": rss}


def _pool_run(workers: int, frames: int, views_per_scene: int) -> float:
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers) as pool:
        pool.apply(np.zeros, (1,))  # start the workers before timing
        start = time.perf_counter()
        jobs = [pool.apply_async(run_worker, (frames, views_per_scene, 100 + w))
                for w in range(workers)]
        for job in jobs:
            job.get()
        return workers * frames / (time.perf_counter() - start)


def matmul_gflops() -> float:
    a = np.random.default_rng(0).random((1024, 1024), dtype=np.float32)
    a @ a
    start = time.perf_counter()
    for _ in range(10):
        a @ a
    return 10 * 2 * 1024**3 / (time.perf_counter() - start) / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=200, help="frames per worker")
    parser.add_argument("--views-per-scene", type=int, default=25)
    parser.add_argument("--memory-frames", type=int, default=500)
    parser.add_argument("--json", default="bench_render.json")
    args = parser.parse_args()

    one = run_worker(args.frames, args.views_per_scene, 1)
    fps1 = _pool_run(1, args.frames, args.views_per_scene)
    fps2 = _pool_run(2, args.frames, args.views_per_scene)
    mem = run_worker(args.memory_frames, args.views_per_scene, 2, memory_every=10)
    rss = np.array(mem["rss"]) / 1e6
    n = one["frames"]
    per_view = {k: 1000 * v / n for k, v in one["stages_s"].items() if k != "physics settle"}
    settle_ms = 1000 * one["stages_s"]["physics settle"] / one["settles"]
    result = {
        "frames_per_worker": n, "views_per_scene": args.views_per_scene,
        "physics_settle_ms_per_scene": settle_ms,
        "physics_ms_per_frame": settle_ms / args.views_per_scene,
        "per_view_ms": per_view, "frame_ms_one_worker": 1000 * one["wall_s"] / n,
        "fps_1_worker": fps1, "fps_2_workers": fps2,
        "rss_mb_first_last_peak": [rss[1], rss[-1], rss.max()],
        "matmul_gflops": matmul_gflops(), "cpu_count": os.cpu_count(),
    }
    rows = [("physics settle (per scene)", f"{settle_ms:.0f} ms"),
            ("physics per frame (amortised)", f"{settle_ms / args.views_per_scene:.1f} ms")]
    rows += [(f"{k} (per view)", f"{v:.1f} ms") for k, v in per_view.items()]
    rows += [("whole frame, one worker", f"{result['frame_ms_one_worker']:.1f} ms"),
             ("frames/s, 1 worker process", f"{fps1:.1f}"),
             ("frames/s, 2 worker processes", f"{fps2:.1f}"),
             (f"RSS over {args.memory_frames} frames (first, last, peak)",
              " / ".join(f"{x:.0f} MB" for x in result["rss_mb_first_last_peak"])),
             ("matmul (same run)", f"{result['matmul_gflops']:.0f} GFLOP/s")]
    print("| measure | value |\n|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
