"""Render and annotate views of a settled scene: the per-frame path of the generator.

``SceneViews`` loads a scene's meshes into one renderer once, then renders any number of
camera poses. Per view: RGB (flat or realistic), instance image and z-depth in one pass, all
full silhouettes in one pass (plus border tiles for truncated instances), and the annotation of
every instance with the shard contract's names (docs/design.md).
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import pyrender

from sim.amodal import crop_to_rle
from sim.assets import Asset
from sim.camera import Intrinsics
from sim.depth_noise import DepthNoise
from sim.geometry import transform_points
from sim.occlusion import (
    SilhouetteCounts,
    count_silhouettes,
    occlusion_factor,
    visible_counts,
)
from sim.render import Renderer, key_lights, to_render_mesh
from sim.scene import Scene

DEPTH_SCALE = 1e-4  # metres per uint16 unit (YCB-Video's factor_depth 10000)


@dataclass
class View:
    """One rendered, annotated frame.

    rgb : (H, W, 3) uint8 or None.  depth : (H, W) uint16 (DEPTH_SCALE m per unit), 0 = none.
    instance : (H, W) uint8, 0 background, i + 1 = row i of ``instances``, 255 = support.
    instances : per-instance arrays (first axis = instance): instance_id, class_id, pose
        (4, 4 float32, object to camera, OpenCV), visible_px, full_px, occlusion, full_px_trunc,
        occlusion_trunc, bbox_visib, bbox_full (int32 x, y, w, h), is_target.
    amodal : per instance, its full in-frame silhouette as COCO run lengths (sim/amodal.py),
        when asked for; else None.
    """

    rgb: np.ndarray | None
    depth: np.ndarray
    instance: np.ndarray
    instances: dict[str, np.ndarray] = field(default_factory=dict)
    T_world_cam: np.ndarray | None = None
    amodal: list[np.ndarray] | None = None


class SceneViews:
    """Renders views of one scene; reuse the renderer across scenes with ``load``.

    ``timings`` accumulates seconds per stage (rgb, instances, silhouettes, annotation) over
    all views rendered, for the benchmarks.
    """

    def __init__(self, renderer: Renderer):
        self.renderer = renderer
        self.timings: dict[str, float] = defaultdict(float)
        self._nodes: list[pyrender.Node] = []
        self._support: list[pyrender.Node] = []
        self._meshes: dict[str, pyrender.Mesh] = {}
        self.scene: Scene | None = None

    def load(self, scene: Scene) -> None:
        """Replace the renderer's meshes with the scene's objects and support."""
        for node in self._nodes + self._support:
            self.renderer.remove(node)
        self.scene = scene
        self._nodes = [self.renderer.add(self._mesh(a), T)
                       for a, T in zip(scene.objects, scene.poses)]
        self._support = [self.renderer.add(to_render_mesh(scene.support_mesh()), np.eye(4))]
        self._hulls = [np.asarray(a.mesh.convex_hull.vertices) for a in scene.objects]

    @contextmanager
    def _timed(self, stage: str):
        start = time.perf_counter()
        yield
        self.timings[stage] += time.perf_counter() - start

    def _mesh(self, asset) -> pyrender.Mesh:
        if asset.name not in self._meshes:
            self._meshes[asset.name] = to_render_mesh(asset.mesh)
        return self._meshes[asset.name]

    @contextmanager
    def placed(self, extra: Sequence[tuple[Asset, np.ndarray]]):
        """Objects added for one view only, as (asset, (4, 4) object-to-world pose) pairs:
        yields their nodes, removes them after."""
        nodes = [self.renderer.add(self._mesh(a), T) for a, T in extra]
        try:
            yield nodes
        finally:
            for node in nodes:
                self.renderer.remove(node)

    def instance_crop(self, T_world_cam: np.ndarray, box: tuple[int, int, int, int],
                      extra_nodes: Sequence = ()) -> np.ndarray:
        """The (h, w) crop ``box`` = (x, y, w, h) of the instance image with ``extra_nodes``
        in the way (rows of the scene's objects as in ``render``, extra objects after them):
        what occlusion control measures while it moves an occluder."""
        with self._timed("control"):
            return self.renderer.instances_in(T_world_cam, self._nodes + list(extra_nodes),
                                              self._support, box)

    def full_px(self, T_world_cam: np.ndarray, rows: Sequence[int]) -> SilhouetteCounts:
        """Full silhouettes of some of the scene's objects (rows), in-frame and truncated."""
        with self._timed("control"):
            poses = np.linalg.inv(T_world_cam)[None] @ self.scene.poses[list(rows)]
            return self._silhouettes(T_world_cam, [self._nodes[i] for i in rows],
                                     [self._hulls[i] for i in rows], poses)

    def _silhouettes(self, T_world_cam, nodes, hulls, poses_cam, keep_masks: bool = False
                     ) -> SilhouetteCounts:
        """count_silhouettes for nodes whose object-frame hulls are at (N, 4, 4) camera poses."""
        hulls_cam = [transform_points(h, P) for h, P in zip(hulls, poses_cam)]
        return count_silhouettes(self.renderer, T_world_cam, nodes, hulls_cam, keep_masks)

    def render(self, T_world_cam: np.ndarray, rgb: bool = True, realistic: bool = False,
               depth_noise: DepthNoise | None = None,
               lights_rng: np.random.Generator | None = None,
               noise_rng: np.random.Generator | None = None,
               extra: Sequence[tuple[Asset, np.ndarray]] = (), amodal: bool = False) -> View:
        """Render and annotate one view; ``extra`` objects (e.g. a placed occluder) are in it
        as instances after the scene's, with ``is_target`` False; ``amodal`` keeps every
        instance's full silhouette (``View.amodal``).

        The two generators feed what only changes the view's appearance: ``lights_rng`` the
        realistic lights (fixed lights without it), ``noise_rng`` the depth noise (needed with
        ``depth_noise``). Neither is drawn from otherwise, so that these options leave every
        other random choice of a run as it is.
        """
        with self.placed(extra) as extra_nodes:
            return self._render(T_world_cam, rgb, realistic, depth_noise, lights_rng, noise_rng,
                                extra, extra_nodes, amodal)

    def _render(self, T_world_cam, rgb, realistic, depth_noise, lights_rng, noise_rng, extra,
                extra_nodes, amodal=False) -> View:
        scene = self.scene
        objects = list(scene.objects) + [a for a, _ in extra]
        poses_world = np.concatenate([scene.poses, np.array([T for _, T in extra]).reshape(
            -1, 4, 4)])
        nodes = self._nodes + list(extra_nodes)
        hulls = self._hulls + [np.asarray(a.mesh.convex_hull.vertices) for a, _ in extra]
        K = self.renderer.intrinsics
        colour = None
        if rgb:
            with self._timed("rgb"):
                if realistic:
                    self.renderer.set_lights(key_lights(T_world_cam, rng=lights_rng))
                colour = self.renderer.rgb(T_world_cam, realistic=realistic)
        with self._timed("instances+depth"):
            instance, depth_m = self.renderer.instances(T_world_cam, nodes, self._support)
            if depth_noise is not None:
                depth_m = depth_noise.apply(depth_m, K, noise_rng)
        T_cam_world = np.linalg.inv(T_world_cam)
        poses = T_cam_world[None] @ poses_world
        with self._timed("silhouettes"):
            sil = self._silhouettes(T_world_cam, nodes, hulls, poses, keep_masks=amodal)
        with self._timed("annotation"):
            visible, bbox_visib = visible_counts(instance, len(nodes))
        n = len(nodes)
        table = {
            "instance_id": np.arange(1, n + 1, dtype=np.int32),
            "class_id": np.array([a.class_id for a in objects], np.int32),
            "pose": poses.astype(np.float32),
            "visible_px": visible.astype(np.int32),
            "full_px": sil.full_px.astype(np.int32),
            "occlusion": occlusion_factor(visible, sil.full_px),
            "full_px_trunc": sil.full_px_trunc.astype(np.int32),
            "occlusion_trunc": occlusion_factor(visible, sil.full_px_trunc),
            "bbox_visib": bbox_visib,
            "bbox_full": sil.bbox_full,
            "is_target": np.concatenate([scene.is_target, np.zeros(len(extra))]).astype(bool),
        }
        depth = np.clip(np.round(depth_m / DEPTH_SCALE), 0, 65535).astype(np.uint16)
        masks = None if not amodal else [crop_to_rle(u0, v0, crop, depth.shape)
                                          for u0, v0, crop in sil.masks]
        return View(colour, depth, instance, table, T_world_cam, masks)


def render_scene_views(scene: Scene, poses: list[np.ndarray], K: Intrinsics, **kwargs):
    """Convenience: render a list of camera poses of one scene with a fresh renderer."""
    with Renderer(K) as renderer:
        views = SceneViews(renderer)
        views.load(scene)
        return [views.render(T, **kwargs) for T in poses]
