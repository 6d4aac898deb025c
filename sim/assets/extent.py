"""Geometry of an asset that occlusion control needs: sizes, stable resting poses, footprints.

Lengths in metres; poses (4, 4) object to world.
"""

from __future__ import annotations

import numpy as np

from sim.assets import Asset
from sim.core.geometry import transform_points

_RESTING: dict[tuple[str, float], tuple[np.ndarray, np.ndarray]] = {}


def hull_vertices(asset: Asset) -> np.ndarray:
    """(V, 3) vertices of the asset's convex hull, object frame."""
    return np.asarray(asset.mesh.convex_hull.vertices)


def radius(asset: Asset) -> float:
    """Bounding-sphere radius: half the diagonal of the asset's extents."""
    return float(np.linalg.norm(asset.extents)) / 2


def resting_poses(asset: Asset, threshold: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(S, 4, 4) stable poses of an asset on the plane z = 0, its footprint centred on the
    origin, and (S,) their probabilities (trimesh's quasi-static estimate, renormalised over
    the poses kept: those of probability ``threshold`` or more); cached by name and
    threshold."""
    key = (asset.name, threshold)
    if key not in _RESTING:
        _RESTING[key] = _stable_poses(asset, threshold)
    return _RESTING[key]


def down_directions(poses: np.ndarray) -> np.ndarray:
    """(S, 3) unit vectors, object frame: the world's down (-z) for each of (S, 4, 4) poses."""
    return -np.asarray(poses)[:, 2, :3]


def base_pose(asset: Asset) -> np.ndarray:
    """(4, 4) the stable pose (on z = 0, footprint centred) that sets the asset on its base:
    of all its stable poses, the one whose down is nearest the object frame's -z (the built-ins
    are built z up; a loaded model stands on the side its frame's -z points to)."""
    poses, _ = resting_poses(asset, threshold=0.0)
    return poses[int(np.argmax(-down_directions(poses)[:, 2]))]


def _stable_poses(asset: Asset, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    transforms, probs = asset.mesh.compute_stable_poses(n_samples=1, threshold=threshold)
    out = []
    for T in transforms:
        T = np.array(T, float)
        lo, hi = asset.mesh.copy().apply_transform(T).bounds
        T[:2, 3] -= (lo[:2] + hi[:2]) / 2
        T[2, 3] -= lo[2]
        out.append(T)
    return np.stack(out), np.asarray(probs, float) / np.sum(probs)


def footprint_radius(asset: Asset, pose: np.ndarray) -> float:
    """Largest horizontal distance of the asset's hull from its origin, rotated by ``pose``
    (its translation is ignored)."""
    hull = transform_points(hull_vertices(asset), pose[:3, :3])
    return float(np.linalg.norm(hull[:, :2], axis=1).max())


def footprint_within(asset: Asset, pose: np.ndarray, half_size: np.ndarray) -> bool:
    """Whether the posed asset's hull lies within |x| <= half_size[0], |y| <= half_size[1]."""
    hull = transform_points(hull_vertices(asset), pose)
    return bool(np.all(np.abs(hull[:, :2]) <= half_size))
