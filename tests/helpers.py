"""Small scenes built by hand for the rendering and occlusion tests."""

from __future__ import annotations

import numpy as np
import trimesh

from sim.assets import Asset, Symmetry
from sim.scene import Scene, SupportBox


def box_asset(size, rgb=(200, 50, 50), name="box", class_id=30) -> Asset:
    mesh = trimesh.creation.box(size)
    mesh.visual.face_colors = [*rgb, 255]
    return Asset(name, class_id, mesh, [np.asarray(mesh.vertices)], 0.1, Symmetry(),
                 np.asarray(mesh.vertices))


def translation(x, y, z) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def hand_scene(assets, poses) -> Scene:
    """A scene with the given objects at the given world poses and a far-away support."""
    far = SupportBox(np.array([0.01, 0.01, 0.01]), np.array([0.0, 0.0, -50.0]))
    return Scene(list(assets), np.stack(poses), np.array([True] + [False] * (len(assets) - 1)),
                 [far], (0.5, 0.5, 0.5), "table", 0)
