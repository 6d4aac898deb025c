"""Generate one shard: scenes, views, annotations and point segments for frames of shard k.

``generate_shard(config, k)`` depends only on (config, k): its random stream is seeded from
(seed, k), its physics client is fresh, and the renderer it reuses keeps no per-shard state.
It is what a local worker process and a Ray task both run.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sim.assets import Catalog, load_catalog
from sim.camera import Intrinsics, ViewSampler
from sim.config import GenerateConfig
from sim.depth_noise import DepthNoise
from sim.physics import Physics, PhysicsSettings
from sim.render import Renderer
from sim.scene import SceneConfig, build_scene
from sim.shards import SCHEMA, ShardWriter, shard_name
from sim.views import DEPTH_SCALE, SceneViews, View

VIEW_TRIES = 10  # views sampled before a frame gives up on showing a target


class _WorkerState:
    """What a worker process keeps between shards: the catalogue and one renderer."""

    def __init__(self, config: GenerateConfig, K: Intrinsics):
        self.key = (config.assets, K)
        self.catalog: Catalog = load_catalog(config.assets)
        self.renderer = Renderer(K)
        self.views = SceneViews(self.renderer)

    def gl_renderer(self) -> str:
        from OpenGL import GL

        self.renderer._gl._platform.make_current()
        name = GL.glGetString(GL.GL_RENDERER)
        return name.decode() if isinstance(name, bytes) else str(name)


_STATE: _WorkerState | None = None


def worker_state(config: GenerateConfig, K: Intrinsics) -> _WorkerState:
    global _STATE
    if _STATE is None or _STATE.key != (config.assets, K):
        if _STATE is not None:
            _STATE.renderer.close()
        _STATE = _WorkerState(config, K)
    return _STATE


def shard_attrs(config: GenerateConfig, K: Intrinsics, catalog: Catalog, k: int) -> dict:
    classes = {catalog.get(n).class_id: catalog.get(n).name for n in catalog.names}
    return {
        "schema": SCHEMA,
        "K": K.K,
        "width": K.width,
        "height": K.height,
        "depth_scale": DEPTH_SCALE,
        "classes": json.dumps(classes),
        "config": json.dumps(config.data_config()),
        "config_hash": config.hash(),
        "physics": json.dumps(PhysicsSettings().to_json()),
        "seed": config.seed,
        "shard": k,
    }


def target_points(view: View, K: Intrinsics, max_points: int,
                  rng: np.random.Generator) -> list[np.ndarray]:
    """Per instance row: (P, 3) float32 camera-frame points of its visible surface (targets
    only, at most ``max_points``, a random subset); (0, 3) for other rows."""
    out = []
    for i, is_target in enumerate(view.instances["is_target"]):
        if not is_target:
            out.append(np.zeros((0, 3), np.float32))
            continue
        v, u = np.nonzero((view.instance == i + 1) & (view.depth > 0))
        if len(u) > max_points:
            keep = np.sort(rng.choice(len(u), max_points, replace=False))
            u, v = u[keep], v[keep]
        z = view.depth[v, u].astype(np.float64) * DEPTH_SCALE
        pts = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1)
        out.append(pts.astype(np.float32))
    return out


def generate_shard(config: GenerateConfig, k: int,
                   progress: Callable[[int], None] | None = None) -> dict:
    """Write shard k of the dataset in ``config.out``; returns its sidecar."""
    K = Intrinsics.ycbv()
    state = worker_state(config, K)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, k]))
    frames = config.shard_frames(k)
    scene_config = SceneConfig(targets=tuple(state.catalog.resolve(o) for o in config.objects),
                               distractors=config.distractors, support=config.support)
    sampler = ViewSampler()
    noise = DepthNoise() if config.depth_noise else None
    writer = ShardWriter(Path(config.out) / shard_name(k), frames,
                         shard_attrs(config, K, state.catalog, k), (K.height, K.width),
                         config.modalities)
    try:
        with Physics(scene_config.physics) as physics:
            for i in range(frames):
                if i % config.views_per_scene == 0:
                    scene = build_scene(state.catalog, scene_config, rng, physics)
                    state.views.load(scene)
                view = _view_with_a_target(state.views, scene, sampler, rng, config, noise)
                images = {"rgb": view.rgb, "depth": view.depth, "instance": view.instance}
                points = (target_points(view, K, config.max_points, rng)
                          if "points" in config.modalities else None)
                writer.write_frame(i, images, view.instances, points)
                if progress is not None:
                    progress(1)
        return writer.commit({"shard": k, "seed": config.seed, "config_hash": config.hash(),
                              "gl_renderer": state.gl_renderer(), "pid": os.getpid()})
    except BaseException:
        writer.abort()
        raise


def _view_with_a_target(views: SceneViews, scene, sampler: ViewSampler, rng,
                        config: GenerateConfig, noise) -> View:
    targets = np.flatnonzero(scene.is_target)
    for _ in range(VIEW_TRIES):
        centre = scene.poses[rng.choice(targets), :3, 3]
        view = views.render(sampler.sample(rng, centre), rgb="rgb" in config.modalities,
                            realistic=config.shading == "realistic", depth_noise=noise, rng=rng)
        if np.any(view.instances["visible_px"][targets] > 0):
            return view
    return view  # a frame of heavy clutter: kept, its targets marked fully occluded
