"""Render and annotate views of a settled scene: the per-frame path of the generator.

``SceneViews`` loads a scene's meshes into one renderer once, then renders any number of
camera poses. Per view: flat RGB, instance image and z-depth in one pass (``Renderer.frame``;
realistic RGB, or none, and the instance pass apart), all full silhouettes in one pass (plus
border tiles for truncated instances), and the annotation of every instance with the shard
contract's names (docs/design.md).
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from sim.annotate.amodal import crop_to_rle
from sim.annotate.depth_models import DepthModel
from sim.annotate.occlusion import (
    SilhouetteCounts,
    count_silhouettes,
    occlusion_factor,
    visible_counts,
)
from sim.assets import Asset
from sim.core.camera import Intrinsics
from sim.core.geometry import transform_points
from sim.render.renderer import Lights, Renderer, key_lights, to_render_mesh
from sim.scene.clutter import Scene

if TYPE_CHECKING:  # pyrender is imported through sim.render, after the GL platform is chosen
    import pyrender

DEPTH_SCALE = 1e-4  # metres per uint16 unit (YCB-Video's factor_depth 10000)


@dataclass(frozen=True)
class Appearance:
    """How views look and what they keep, fixed for a shard: RGB or not, flat or ``realistic``
    shading, a depth sensor model (``depth_noise``, sim/annotate/depth_models.py) or none,
    amodal masks or not.

    A model that ``uses_colour`` (structured-light's dark-surface holes) gets the view's flat
    colour: the RGB image when it is flat, else a flat colour pass rendered for it alone (with
    realistic shading or without rgb among the modalities).

    The two generators feed what only changes a view's appearance: ``lights_rng`` the
    realistic lights (fixed lights without it), ``noise_rng`` the depth noise (needed with
    ``depth_noise``). Neither is drawn from otherwise, so that these options leave every other
    random choice of a run as it is.
    """

    rgb: bool = True
    realistic: bool = False
    depth_noise: DepthModel | None = None
    amodal: bool = False
    lights_rng: np.random.Generator | None = None
    noise_rng: np.random.Generator | None = None

    def __post_init__(self):
        if self.depth_noise is not None and self.noise_rng is None:
            raise ValueError("Appearance: depth_noise needs noise_rng")


DEFAULT_APPEARANCE = Appearance()


@dataclass
class View:
    """One rendered, annotated frame.

    rgb : (H, W, 3) uint8 or None.  depth : (H, W) uint16 (DEPTH_SCALE m per unit), 0 = none.
    instance : (H, W) uint8, 0 background, i + 1 = row i of ``instances``, 255 = support.
    instances : per-instance arrays (first axis = instance): instance_id, class_id, pose
        (4, 4 float32, object to camera, OpenCV), visible_px, full_px, occlusion, full_px_trunc,
        occlusion_trunc, bbox_visib, bbox_full (int32 x, y, w, h), is_target.
    amodal : per instance, its full in-frame silhouette as COCO run lengths
        (sim/annotate/amodal.py), when asked for; else None.
    lights : realistic shading's lights, None with flat shading.
    noise_state : the depth noise generator's state before this view drew from it (numpy's
        ``bit_generator.state``), None without depth noise: what replaying the view needs.
    """

    rgb: np.ndarray | None
    depth: np.ndarray
    instance: np.ndarray
    instances: dict[str, np.ndarray] = field(default_factory=dict)
    T_world_cam: np.ndarray | None = None
    amodal: list[np.ndarray] | None = None
    lights: Lights | None = None
    noise_state: dict | None = None


class SceneViews:
    """Renders views of one scene with one ``Appearance``; reuse the renderer across scenes
    with ``load``. ``meshes`` (asset name -> render mesh of the renderer's context) is a cache
    that outlives this object when given (a worker's, across shards).

    ``timings`` accumulates seconds per stage (rgb+instances+depth, or rgb and
    instances+depth apart, depth noise, silhouettes, annotation) over all views rendered, for
    the benchmarks.
    """

    def __init__(self, renderer: Renderer, appearance: Appearance = DEFAULT_APPEARANCE,
                 meshes: dict[str, pyrender.Mesh] | None = None):
        self.renderer = renderer
        self.appearance = appearance
        self.timings: dict[str, float] = defaultdict(float)
        self._nodes: list[pyrender.Node] = []
        self._support: list[pyrender.Node] = []
        self._meshes: dict[str, pyrender.Mesh] = {} if meshes is None else meshes
        self._hulls: list[np.ndarray] = []  # per scene object: (V, 3) object-frame hull
        self.scene: Scene | None = None

    def __enter__(self) -> SceneViews:
        return self

    def __exit__(self, *exc) -> None:
        self.clear()

    def clear(self) -> None:
        """Take the loaded scene's objects and support out of the renderer (which others may
        go on using: a worker's, for its next shard)."""
        for node in self._nodes + self._support:
            self.renderer.remove(node)
        self._nodes, self._support, self._hulls, self.scene = [], [], [], None

    def load(self, scene: Scene) -> None:
        """Replace the renderer's meshes with the scene's objects and support."""
        self.clear()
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

    def render(self, T_world_cam: np.ndarray,
               extra: Sequence[tuple[Asset, np.ndarray]] = (), lights: Lights | None = None
               ) -> View:
        """Render and annotate one view with the views' Appearance; ``extra`` objects (e.g. a
        placed occluder) are in it as instances after the scene's, with ``is_target`` False;
        with ``Appearance.amodal`` every instance's full silhouette is kept (``View.amodal``).
        Realistic shading uses ``lights``, else lights drawn from ``Appearance.lights_rng``
        (fixed lights without it)."""
        with self.placed(extra) as extra_nodes:
            return self._render(T_world_cam, extra, extra_nodes, lights)

    def _render(self, T_world_cam, extra, extra_nodes, lights) -> View:
        look = self.appearance
        scene = self.scene
        objects = list(scene.objects) + [a for a, _ in extra]
        poses_world = np.concatenate([scene.poses, np.array([T for _, T in extra]).reshape(
            -1, 4, 4)])
        nodes = self._nodes + list(extra_nodes)
        hulls = self._hulls + [np.asarray(a.mesh.convex_hull.vertices) for a, _ in extra]
        K = self.renderer.intrinsics
        colour = None
        if look.rgb and not look.realistic:
            with self._timed("rgb+instances+depth"):
                colour, instance, depth_m = self.renderer.frame(T_world_cam, nodes,
                                                                self._support)
        else:
            if look.rgb:
                if lights is None:
                    lights = Lights() if look.lights_rng is None else Lights.draw(look.lights_rng)
                with self._timed("rgb"):
                    self.renderer.set_lights(key_lights(T_world_cam, lights))
                    colour = self.renderer.rgb(T_world_cam, realistic=True)
            with self._timed("instances+depth"):
                instance, depth_m = self.renderer.instances(T_world_cam, nodes, self._support)
        noise_state = None
        if look.depth_noise is not None:
            noise_state = look.noise_rng.bit_generator.state
            with self._timed("depth noise"):
                flat = None
                if look.depth_noise.uses_colour:
                    flat = colour if look.rgb and not look.realistic else self.renderer.rgb(
                        T_world_cam)
                depth_m = look.depth_noise.apply(depth_m, K, look.noise_rng, flat)
        T_cam_world = np.linalg.inv(T_world_cam)
        poses = T_cam_world[None] @ poses_world
        with self._timed("silhouettes"):
            sil = self._silhouettes(T_world_cam, nodes, hulls, poses, keep_masks=look.amodal)
        with self._timed("annotation"):
            visible, bbox_visib = visible_counts(instance, len(nodes), sil.bbox_full)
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
        depth = depth_units(depth_m)
        masks = None if not look.amodal else [crop_to_rle(u0, v0, crop, depth.shape)
                                          for u0, v0, crop in sil.masks]
        return View(colour, depth, instance, table, T_world_cam, masks, lights, noise_state)


def depth_units(depth_m: np.ndarray) -> np.ndarray:
    """(H, W) z-depth in metres -> uint16 in DEPTH_SCALE units, rounded, clipped to
    0..65535 (``np.clip(np.round(depth_m / DEPTH_SCALE), 0, 65535)``, in place)."""
    units = np.divide(depth_m, DEPTH_SCALE)
    np.round(units, out=units)
    np.clip(units, 0, 65535, out=units)
    return units.astype(np.uint16)


def render_scene_views(scene: Scene, poses: list[np.ndarray], K: Intrinsics,
                       appearance: Appearance = DEFAULT_APPEARANCE) -> list[View]:
    """Convenience: render a list of camera poses of one scene with a fresh renderer."""
    with Renderer(K) as renderer:
        views = SceneViews(renderer, appearance)
        views.load(scene)
        return [views.render(T) for T in poses]
