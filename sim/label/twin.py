"""The synthetic twin of an annotated real frame: its objects' meshes at their annotated poses
and the support as the plane fitted to the real depth (sim-annotate's ``support_plane``),
rendered by our renderer, for comparing our depth with the real sensor's
(scripts/bench_realism.py) and our networks on both (studies/14_real_drill/twin.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from sim.core.camera import Intrinsics
from sim.render.renderer import SUPPORT_LABEL, Renderer, to_render_mesh

SUPPORT_GREY = 128


@dataclass(frozen=True)
class TwinRender:
    """depth: (H, W) float32 clean z-depth (metres, 0 = none); colour: (H, W, 3) uint8 flat
    colour; instance: (H, W) uint8, k + 1 where the k-th mesh is seen, SUPPORT_LABEL (255) on
    the support, 0 elsewhere."""

    depth: np.ndarray
    colour: np.ndarray
    instance: np.ndarray

    @property
    def objects(self) -> np.ndarray:
        """(H, W) bool: where any of the meshes is seen."""
        return (self.instance > 0) & (self.instance < SUPPORT_LABEL)

    @property
    def support(self) -> np.ndarray:
        """(H, W) bool: where the support is seen."""
        return self.instance == SUPPORT_LABEL


def support_mesh() -> trimesh.Trimesh:
    """A 4 x 4 m slab 1 cm thick, its top face at z = 0 of its frame, grey."""
    slab = trimesh.creation.box((4.0, 4.0, 0.01))
    slab.apply_translation([0.0, 0.0, -0.005])
    slab.visual.face_colors = [SUPPORT_GREY, SUPPORT_GREY, SUPPORT_GREY, 255]
    return slab


def plane_pose(normal: np.ndarray, offset: float, near: np.ndarray) -> np.ndarray:
    """(4, 4) camera pose of the slab: its z along the plane's (3,) unit normal, its origin the
    point of the plane n . x = offset (metres) nearest the (3,) point ``near``."""
    n = np.asarray(normal, float)
    x = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(n, x), n], axis=1)
    pose[:3, 3] = near - (near @ n - offset) * n
    return pose


def render_twin(camera: Intrinsics, meshes: list[trimesh.Trimesh], poses: list[np.ndarray],
                plane: dict) -> TwinRender:
    """The twin seen by ``camera``: ``meshes`` (metres) at their (4, 4) object-to-camera
    ``poses``, the support slab on ``plane`` (``{"normal": (3,), "offset": metres}``, in the
    camera frame) under their centroid."""
    with Renderer(camera) as renderer:
        nodes = [renderer.add(to_render_mesh(m), P) for m, P in zip(meshes, poses)]
        centre = np.mean([P[:3, 3] for P in poses], axis=0)
        slab = renderer.add(to_render_mesh(support_mesh()),
                            plane_pose(plane["normal"], plane["offset"], centre))
        instance, depth = renderer.instances(np.eye(4), nodes, [slab])
        colour = renderer.rgb(np.eye(4))
    return TwinRender(np.asarray(depth, np.float32), colour, instance)
