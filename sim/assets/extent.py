"""Geometry of an asset that occlusion control needs: sizes, stable resting poses, footprints.

Lengths in metres; poses (4, 4) object to world.
"""

from __future__ import annotations

import numpy as np

from sim.assets import Asset
from sim.core.geometry import transform_points

_RESTING: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def hull_vertices(asset: Asset) -> np.ndarray:
    """(V, 3) vertices of the asset's convex hull, object frame."""
    return np.asarray(asset.mesh.convex_hull.vertices)


def radius(asset: Asset) -> float:
    """Bounding-sphere radius: half the diagonal of the asset's extents."""
    return float(np.linalg.norm(asset.extents)) / 2


def resting_poses(asset: Asset) -> tuple[np.ndarray, np.ndarray]:
    """(S, 4, 4) stable poses of an asset on the plane z = 0, its footprint centred on the
    origin, and (S,) their probabilities (trimesh's quasi-static estimate); cached by name."""
    if asset.name not in _RESTING:
        _RESTING[asset.name] = _stable_poses(asset)
    return _RESTING[asset.name]


def _stable_poses(asset: Asset) -> tuple[np.ndarray, np.ndarray]:
    transforms, probs = asset.mesh.compute_stable_poses(n_samples=1, threshold=0.02)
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
