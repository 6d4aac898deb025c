"""Benchmark the per-frame path: physics settle, render passes, annotation, compression.

A 10-object scene (one target, nine distractors) at 640x480, llvmpipe with one render thread
per worker (LP_NUM_THREADS=1). Prints a table and writes JSON (--json). Frames per second are
measured for one and for two worker processes in the same run; resident memory is sampled over
--memory-frames frames of one worker. Compression is the shard writer's own write of each frame
(``write_image`` of sim/dataset/shards.py, h5py's dataset write in a tree without it) with the
generator's default image codec, into an in-memory file holding the shard's image datasets.

The peer: pybullet's own renderer (``getCameraImage`` with TinyRenderer: rgb, depth and
segmentation, which gives no unoccluded silhouettes and so no O) renders the same scenes' render
meshes from the same cameras in the same worker, and our frames/s is printed as a ratio to its
(``ours_over_tinyrenderer_fps``), with the same ratio in CPU time of the worker process (its
threads included), which other load on the machine moves less than wall time.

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


class TinyRendererPeer:
    """pybullet's TinyRenderer on its own client: the scene's render meshes (one colour each)
    and support boxes as visual shapes, rendered at the same intrinsics and camera poses."""

    def __init__(self, K):
        import pybullet as pb

        self.pb, self.K = pb, K
        self.client = pb.connect(pb.DIRECT)
        self.near, self.far = 0.05, 10.0
        w, h, n, f = K.width, K.height, self.near, self.far
        P = np.array([[2 * K.fx / w, 0, 1 - 2 * K.cx / w, 0],
                      [0, 2 * K.fy / h, 2 * K.cy / h - 1, 0],
                      [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                      [0, 0, -1, 0]])
        self.projection = P.T.flatten().tolist()  # column-major, as OpenGL

    def load(self, scene) -> None:
        pb = self.pb
        pb.resetSimulation(physicsClientId=self.client)
        for asset, T in zip(scene.objects, scene.poses):
            mesh = asset.mesh
            rgba = np.asarray(mesh.visual.face_colors, float).mean(0) / 255
            shape = pb.createVisualShape(pb.GEOM_MESH, vertices=mesh.vertices.tolist(),
                                         indices=mesh.faces.flatten().tolist(),
                                         rgbaColor=rgba.tolist(), physicsClientId=self.client)
            self._body(shape, T)
        for box in scene.support:
            shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=(box.size / 2).tolist(),
                                         rgbaColor=[*scene.support_rgb, 1],
                                         physicsClientId=self.client)
            T = np.eye(4)
            T[:3, 3] = box.centre
            self._body(shape, T)

    def _body(self, visual: int, T: np.ndarray) -> None:
        from scipy.spatial.transform import Rotation

        self.pb.createMultiBody(0, -1, visual, basePosition=T[:3, 3].tolist(),
                                baseOrientation=Rotation.from_matrix(T[:3, :3]).as_quat().tolist(),
                                physicsClientId=self.client)

    def render(self, T_world_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, W, 4) rgba uint8, (H, W) z-depth in metres, (H, W) segmentation (body id)."""
        from sim.core.camera import opencv_to_opengl_pose

        view = np.linalg.inv(opencv_to_opengl_pose(T_world_cam)).T.flatten().tolist()
        _, _, rgba, zbuf, seg = self.pb.getCameraImage(
            self.K.width, self.K.height, view, self.projection,
            renderer=self.pb.ER_TINY_RENDERER, physicsClientId=self.client)
        zbuf = np.asarray(zbuf, np.float32).reshape(self.K.height, self.K.width)
        n, f = self.near, self.far
        depth = f * n / (f - (f - n) * zbuf)
        return np.asarray(rgba, np.uint8).reshape(self.K.height, self.K.width, 4), depth, \
            np.asarray(seg).reshape(self.K.height, self.K.width)

    def close(self) -> None:
        self.pb.disconnect(self.client)


RING = 8  # frames of each in-memory shard the benchmark writes into


def run_worker(frames: int, views_per_scene: int, seed: int, memory_every: int = 0,
               peer: bool = False) -> dict:
    """Generate ``frames`` frames the way the generator does; returns seconds per stage, and
    with ``peer`` the seconds TinyRenderer took for the same views (not in ``wall_s``)."""
    import h5py
    import psutil

    from sim.annotate.views import SceneViews
    from sim.assets import load_catalog
    from sim.core.camera import Intrinsics, ViewSampler
    from sim.dataset.shards import image_compression

    try:
        from sim.dataset.shards import chunk_encoder, write_image
    except ImportError:  # a tree from before the writer encoded its chunks: h5py's write
        def chunk_encoder(dataset):
            return None

        def write_image(dataset, i, image, encoder=None):
            dataset[i] = image
    from sim.generate.config import GenerateConfig
    from sim.render.renderer import Renderer
    from sim.scene.clutter import SceneConfig, build_scene
    from sim.scene.physics import Physics

    catalog = load_catalog()
    config = SceneConfig(distractors=(9, 9))
    rng = np.random.default_rng(seed)
    sampler = ViewSampler()
    codec = GenerateConfig().compression
    compression = image_compression(codec)
    stages = {"physics settle": 0.0, f"compression ({codec})": 0.0}
    rss = []
    process = psutil.Process()
    settles = 0
    K = Intrinsics.ycbv()
    tiny = TinyRendererPeer(K) if peer else None
    tiny_s, tiny_cpu, tiny_agree = 0.0, 0.0, []
    h5 = None
    with Renderer(K) as renderer, Physics() as physics:
        views = SceneViews(renderer)
        # warm, as a worker is after its first scenes: every asset built, its collision
        # pieces written and its render mesh made (a worker pays this once, at start-up)
        for asset in catalog:
            views._mesh(asset)
            physics.remove(physics.add_object(asset, np.eye(4)))
        start, cpu = time.perf_counter(), time.process_time()
        for f in range(frames):
            if f % views_per_scene == 0:
                t = time.perf_counter()
                views.load(build_scene(catalog, config, rng, physics))
                stages["physics settle"] += time.perf_counter() - t
                settles += 1
                if tiny is not None:
                    paused, paused_cpu = time.perf_counter(), time.process_time()
                    tiny.load(views.scene)
                    start += time.perf_counter() - paused
                    cpu += time.process_time() - paused_cpu
            T_world_cam = sampler.sample(rng, views.scene.target_centre)
            view = views.render(T_world_cam)
            images = {"rgb": view.rgb, "depth": view.depth, "instance": view.instance}
            if f % RING == 0:  # a fresh in-memory shard of RING frames (not timed)
                paused, paused_cpu = time.perf_counter(), time.process_time()
                if h5 is not None:
                    h5.close()
                h5 = h5py.File(io.BytesIO(), "w")
                datasets = {name: h5.create_dataset(name, (RING, *a.shape), a.dtype,
                                                    chunks=(1, *a.shape), **compression)
                            for name, a in images.items()}
                encoders = {name: chunk_encoder(d) for name, d in datasets.items()}
                start += time.perf_counter() - paused
                cpu += time.process_time() - paused_cpu
            t = time.perf_counter()
            for name, image in images.items():
                write_image(datasets[name], f % RING, image, encoders[name])
            h5.flush()  # h5py's write compresses a chunk when HDF5's cache lets it go
            stages[f"compression ({codec})"] += time.perf_counter() - t
            if tiny is not None:  # not in our wall time
                paused, paused_cpu = time.perf_counter(), time.process_time()
                _, _, seg = tiny.render(T_world_cam)
                tiny_s += time.perf_counter() - paused
                tiny_cpu += time.process_time() - paused_cpu
                start += time.perf_counter() - paused
                cpu += time.process_time() - paused_cpu
                tiny_agree.append(np.mean((seg >= 0) == (view.instance > 0)))
            if memory_every and f % memory_every == 0:
                rss.append(process.memory_info().rss)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    if h5 is not None:
        h5.close()
    if tiny is not None:
        tiny.close()
    stages.update(views.timings)
    return {"frames": frames, "wall_s": wall, "cpu_s": cpu, "stages_s": stages,
            "settles": settles, "rss": rss, "tiny_s": tiny_s, "tiny_cpu_s": tiny_cpu,
            "tiny_mask_agreement": float(np.mean(tiny_agree)) if tiny_agree else None}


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

    one = run_worker(args.frames, args.views_per_scene, 1, peer=True)
    fps1 = _pool_run(1, args.frames, args.views_per_scene)
    fps2 = _pool_run(2, args.frames, args.views_per_scene)
    mem = run_worker(args.memory_frames, args.views_per_scene, 2, memory_every=10)
    rss = np.array(mem["rss"]) / 1e6
    n = one["frames"]
    per_view = {k: 1000 * v / n for k, v in one["stages_s"].items() if k != "physics settle"}
    settle_ms = 1000 * one["stages_s"]["physics settle"] / one["settles"]
    tiny_ms = 1000 * one["tiny_s"] / n
    frame_ms = 1000 * one["wall_s"] / n
    cpu_ratio = one["tiny_cpu_s"] / one["cpu_s"]
    result = {
        "frames_per_worker": n, "views_per_scene": args.views_per_scene,
        "physics_settle_ms_per_scene": settle_ms,
        "physics_ms_per_frame": settle_ms / args.views_per_scene,
        "per_view_ms": per_view, "frame_ms_one_worker": frame_ms,
        "tinyrenderer_ms_per_frame": tiny_ms, "ours_over_tinyrenderer_fps": tiny_ms / frame_ms,
        "cpu_ms_per_frame": 1000 * one["cpu_s"] / n,
        "tinyrenderer_cpu_ms_per_frame": 1000 * one["tiny_cpu_s"] / n,
        "ours_over_tinyrenderer_cpu": cpu_ratio,
        "tinyrenderer_foreground_agreement": one["tiny_mask_agreement"],
        "fps_1_worker": fps1, "fps_2_workers": fps2,
        "rss_mb_first_last_peak": [rss[1], rss[-1], rss.max()],
        "matmul_gflops": matmul_gflops(), "cpu_count": os.cpu_count(),
    }
    rows = [("physics settle (per scene)", f"{settle_ms:.0f} ms"),
            ("physics per frame (amortised)", f"{settle_ms / args.views_per_scene:.1f} ms")]
    rows += [(f"{k} (per view)", f"{v:.1f} ms") for k, v in per_view.items()]
    rows += [("whole frame, one worker", f"{frame_ms:.1f} ms"),
             ("peer: pybullet TinyRenderer rgb+depth+seg, same views", f"{tiny_ms:.1f} ms"),
             ("our frames/s / TinyRenderer frames/s (one worker)", f"{tiny_ms / frame_ms:.2f}"),
             ("  the same in CPU time: TinyRenderer's CPU ms / ours",
              f"{result['tinyrenderer_cpu_ms_per_frame']:.1f} / "
              f"{result['cpu_ms_per_frame']:.1f} ms = {cpu_ratio:.2f}"),
             ("  (foreground pixels where both agree)",
              f"{100 * result['tinyrenderer_foreground_agreement']:.1f} %"),
             ("frames/s, 1 worker process", f"{fps1:.1f}"),
             ("frames/s, 2 worker processes", f"{fps2:.1f}"),
             (f"RSS over {args.memory_frames} frames (first, last, peak)",
              " / ".join(f"{x:.0f} MB" for x in result["rss_mb_first_last_peak"])),
             ("matmul (same run)", f"{result['matmul_gflops']:.0f} GFLOP/s")]
    print("| measure | value |\n|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")
    print(f"\nours_over_tinyrenderer_fps = {result['ours_over_tinyrenderer_fps']:.2f} "
          f"(goal 3.5; CPU time {cpu_ratio:.2f}), load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with open(args.json, "w") as fh:
        json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
