"""Generate one shard: scenes, views, annotations and point segments for frames of shard k.

``generate_shard(config, k)`` depends only on (config, k): its random streams are spawned from
(seed, k), its physics client is fresh, and the renderer it reuses keeps no per-shard state.
It is what a local worker process and a Ray task both run.

One stream per purpose (``ShardStreams``): options that only change how a view looks or what
is stored (``--depth-noise``, ``--shading``, ``--modalities``) draw from their own streams, so
they leave the scenes, the views, the occluders placed and every O of a seed as they are.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from sim.annotate.depth_models import depth_noise_model, describe
from sim.annotate.views import DEPTH_SCALE, Appearance, SceneViews, View
from sim.assets import Catalog, load_catalog
from sim.control.controller import OcclusionController, PlacedOccluder
from sim.control.request import frame_requests
from sim.core.camera import Intrinsics, ViewSampler
from sim.core.geometry import backproject
from sim.dataset.scene_file import encode_lines
from sim.dataset.shards import SCHEMA, ShardWriter, shard_name
from sim.generate.config import GenerateConfig
from sim.generate.scene_records import MadeFrame, SceneRecorder
from sim.render.renderer import Renderer
from sim.scene.clutter import Scene, SceneConfig, build_scene
from sim.scene.physics import Physics, PhysicsSettings

VIEW_TRIES = 10  # views sampled before a frame gives up on showing a target


class ShardStreams(NamedTuple):
    """A shard's independent random streams, one per purpose, spawned from (seed, k)."""

    scene: np.random.Generator  # objects, their drops, the support
    views: np.random.Generator  # camera poses of uncontrolled frames
    control: np.random.Generator  # occlusion levels, views and occluders of controlled frames
    lights: np.random.Generator  # realistic shading's lights
    depth_noise: np.random.Generator
    points: np.random.Generator  # the stored subset of each segment's points
    camera: np.random.Generator  # the camera of each scene (--camera ycbv); spawned last, so
    #                              that the streams before it are those of earlier versions

    @classmethod
    def spawn(cls, seed: int, k: int) -> ShardStreams:
        children = np.random.SeedSequence([seed, k]).spawn(len(cls._fields))
        return cls(*(np.random.default_rng(c) for c in children))


class _WorkerState:
    """What a worker process keeps between shards: the catalogue, one renderer (its OpenGL
    context) per camera of ``--camera``, made on first use, and the render meshes made in each
    context."""

    def __init__(self, config: GenerateConfig):
        cv2.setNumThreads(1)  # one worker process per core: OpenCV's own threads only contend
        self.key = (config.assets, config.camera)
        self.catalog: Catalog = load_catalog(config.assets)
        self.cameras = config.cameras()
        self._renderers: dict[str, Renderer] = {}
        self.meshes: dict[str, dict] = {}  # camera -> asset name -> render mesh

    def renderer(self, camera: str) -> Renderer:
        if camera not in self._renderers:
            self._renderers[camera] = Renderer(self.cameras[camera])
            self.meshes[camera] = {}
        return self._renderers[camera]

    def gl_renderer(self) -> str:
        return self.renderer(next(iter(self.cameras))).renderer_name()

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()


_STATE: _WorkerState | None = None


def worker_state(config: GenerateConfig) -> _WorkerState:
    """This process's worker state for ``config``, built on first use (or when the assets or
    the cameras change): a local worker builds it when it starts, before its first shard."""
    global _STATE
    if _STATE is None or _STATE.key != (config.assets, config.camera):
        if _STATE is not None:
            _STATE.close()
        _STATE = _WorkerState(config)
        _STATE.renderer(next(iter(_STATE.cameras)))  # the first context, at start-up
    return _STATE


def appearance(config: GenerateConfig, streams: ShardStreams) -> Appearance:
    """The Appearance of every view of a shard: what ``--modalities``, ``--shading`` and
    ``--depth-noise`` ask for, drawing from the shard's own lights and noise streams."""
    return Appearance(rgb="rgb" in config.modalities, realistic=config.shading == "realistic",
                      depth_noise=None if config.depth_noise == "none"
                      else depth_noise_model(config.depth_noise),
                      amodal="amodal" in config.modalities, lights_rng=streams.lights,
                      noise_rng=streams.depth_noise)


class SceneFrames:
    """A shard's frames and the scene each is a view of: a freshly settled scene every
    ``views_per_scene`` frames, seen by a camera drawn for it (``choose``) and loaded into that
    camera's views; ``replace`` settles a new one at once (occlusion control's retry), for this
    frame and those after it until the next is due."""

    def __init__(self, frames: int, views_per_scene: int, build: Callable[[], Scene],
                 choose: Callable[[], str], views: dict[str, SceneViews]):
        self.frames, self.views_per_scene = frames, views_per_scene
        self._build, self._choose, self._views = build, choose, views
        self.scene: Scene | None = None
        self.camera: str = ""

    def __iter__(self) -> Iterator[tuple[int, Scene]]:
        for i in range(self.frames):
            if i % self.views_per_scene == 0:
                self.replace()
            yield i, self.scene

    @property
    def views(self) -> SceneViews:
        """The views of the current scene's camera."""
        return self._views[self.camera]

    def replace(self) -> Scene:
        self.camera = self._choose()
        self.scene = self._build()
        self.views.load(self.scene)
        return self.scene


def shard_attrs(config: GenerateConfig, size: tuple[int, int], catalog: Catalog, k: int) -> dict:
    """The attributes of shard k (its cameras are per frame, ``K`` and ``camera``); ``size``:
    (width, height) of its images, pixels."""
    classes = catalog.class_table()
    return {
        "schema": SCHEMA,
        "width": size[0],
        "height": size[1],
        "depth_scale": DEPTH_SCALE,
        "classes": json.dumps(classes),
        "config": json.dumps(config.data_config()),
        "config_hash": config.hash(),
        "physics": json.dumps(PhysicsSettings().to_json()),
        "depth_noise_model": json.dumps(describe(config.depth_noise)),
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
        pts = backproject(view.depth, K.K, (view.instance == i + 1) & (view.depth > 0),
                          DEPTH_SCALE)
        if len(pts) > max_points:
            pts = pts[np.sort(rng.choice(len(pts), max_points, replace=False))]
        out.append(pts)
    return out


def generate_shard(config: GenerateConfig, k: int,
                   progress: Callable[[int], None] | None = None) -> dict:
    """Write shard k of the dataset in ``config.out``; returns its sidecar. Its frames are
    simulated, or with ``config.scenes`` replayed from that scene file (sim/generate/replay.py)."""
    state = worker_state(config)
    cameras = state.cameras
    width, height = image_size(cameras)
    streams = ShardStreams.spawn(config.seed, k)
    frames = config.shard_frames(k)
    writer = ShardWriter(Path(config.out) / shard_name(k), frames,
                         shard_attrs(config, (width, height), state.catalog, k),
                         (height, width), config.modalities, config.compression)
    recorder = SceneRecorder(k, k * config.frames_per_shard)
    try:
        with ExitStack() as stack:
            look = appearance(config, streams)
            views = {c: stack.enter_context(SceneViews(state.renderer(c), look, state.meshes[c]))
                     for c in cameras}
            if config.scenes is None:
                made_frames = simulated_frames(config, k, state.catalog, streams, views, stack)
            else:
                from sim.generate.replay import replayed_frames

                made_frames = replayed_frames(config, k, state.catalog, views, look)
            for i, made in enumerate(made_frames):
                view = made.view
                view.instances.update(control_columns(view, made.level, made.attempts,
                                                      made.occluder))
                view.instances["left_bin"] = np.full(len(view.instances["instance_id"]),
                                                     made.scene.left_bin, np.int16)
                K = cameras[made.camera]
                images = {"rgb": view.rgb, "depth": view.depth, "instance": view.instance}
                points = (target_points(view, K, config.max_points, streams.points)
                          if "points" in config.modalities else None)
                writer.write_frame(i, made.camera, K.K, images, view.instances, points,
                                   view.amodal)
                recorder.add(i, made)
                if progress is not None:
                    progress(1)
            writer.write_scenes(encode_lines(recorder.records()), recorder.models())
        return writer.commit({"shard": k, "seed": config.seed, "config_hash": config.hash(),
                              "gl_renderer": state.gl_renderer(), "pid": os.getpid()})
    except BaseException:
        writer.abort()
        raise


def simulated_frames(config: GenerateConfig, k: int, catalog: Catalog, streams: ShardStreams,
                     views: dict[str, SceneViews], stack: ExitStack) -> Iterator[MadeFrame]:
    """Shard k's frames from its random streams: scenes settled by physics (a client entered
    into ``stack``), views drawn, occlusion controlled as the config asks."""
    scene_config = SceneConfig(targets=tuple(catalog.resolve(o) for o in config.objects),
                               distractors=config.distractors, support=config.support,
                               placement=config.placement)
    physics = stack.enter_context(Physics(scene_config.physics))
    frames = config.shard_frames(k)
    requests = frame_requests(frames, streams.control, config.occlusion, config.occlusion_dist,
                              config.occlusion_tolerance, config.occlusion_variant,
                              config.occluder)
    names = list(views)

    def choose() -> str:  # one camera per scene, evenly, from its own stream
        return names[int(streams.camera.integers(len(names)))] if len(names) > 1 else names[0]

    control = {c: OcclusionController(v, physics, catalog) for c, v in views.items()}
    scenes = SceneFrames(frames, config.views_per_scene, lambda: build_scene(
        catalog, scene_config, streams.scene, physics), choose, views)
    sampler = ViewSampler()
    for i, scene in scenes:
        if requests is None:
            yield MadeFrame(scene, scenes.camera,
                            _view_with_a_target(scenes.views, scene, sampler, streams.views))
            continue
        view, record = control[scenes.camera].view(scene, requests[i], streams.control)
        if not record.reached:  # its target may be buried: a fresh scene (and its camera,
            fresh = scenes.replace()  # so replaced before its controller is chosen)
            view, again = control[scenes.camera].view(fresh, requests[i], streams.control)
            record = record.merge(again)
        yield MadeFrame(scenes.scene, scenes.camera, view, requests[i].level, record.attempts,
                        record.occluder)


def image_size(cameras: dict[str, Intrinsics]) -> tuple[int, int]:
    """(width, height) that every camera of a dataset shares (its images are one size)."""
    sizes = {(c.width, c.height) for c in cameras.values()}
    if len(sizes) != 1:
        raise ValueError(f"cameras of different image sizes: {sorted(sizes)}")
    return sizes.pop()


def control_columns(view: View, level: float | None = None, attempts: int = 1,
                    occluder: PlacedOccluder | None = None) -> dict[str, np.ndarray]:
    """The occlusion-control columns of a view's instance rows: ``occlusion_target`` (the
    ``level`` asked for, targets only; NaN when not controlled), ``attempts`` (views tried for
    the frame), ``placed_occluder`` (the row is the ``occluder`` placed for this view, the last
    row) and ``floating_occluder`` (that occluder floats, on its row and on the targets')."""
    n = len(view.instances["instance_id"])
    target = view.instances["is_target"]
    placed = np.zeros(n, bool)
    floating = np.zeros(n, bool)
    if occluder is not None:
        placed[-1] = True
        floating[target | placed] = occluder.placement == "floating"
    return {
        "occlusion_target": np.where(target, np.nan if level is None else level,
                                     np.nan).astype(np.float32),
        "attempts": np.full(n, attempts, np.int16),
        "placed_occluder": placed,
        "floating_occluder": floating,
    }


def _view_with_a_target(views: SceneViews, scene: Scene, sampler: ViewSampler,
                        rng: np.random.Generator) -> View:
    targets = np.flatnonzero(scene.is_target)
    for _ in range(VIEW_TRIES):
        centre = scene.poses[rng.choice(targets), :3, 3]
        view = views.render(sampler.sample(rng, centre))
        if np.any(view.instances["visible_px"][targets] > 0):
            return view
    return view  # a frame of heavy clutter: kept, its targets marked fully occluded
