"""Upright start poses (``--placement upright``): each object stood on its base, at a random yaw
about the support's normal (+z), just above the support or on the objects set down before it.

Hand-set scenes (YCB-Video's) stand bottles, boxes, cans, the pitcher and the drill on their
bases; random drops seldom leave tall objects so (studies/13_resting_poses). The base is the
stable pose nearest the object frame's -z (``sim/assets/extent.py base_pose``). Lengths in
metres, poses (4, 4) object to world; the support's top face is at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from sim.assets import Asset
from sim.assets.extent import base_pose

#: how objects are set down: dropped at a random orientation onto the heap below
#: (sim/scene/clutter.py drop_poses), or stood on their base just above the support (here)
Placement = Literal["drop", "upright"]

#: positions tried per object; the lowest is kept (on the support when one clears the others)
PLACE_TRIES = 20


@dataclass(frozen=True)
class Obstacles:
    """Upright cylinders that hold bodies already set down (world frame): (M, 2) axis
    positions, (M,) radii and (M,) top heights."""

    xy: np.ndarray
    radius: np.ndarray
    top: np.ndarray

    @classmethod
    def none(cls) -> Obstacles:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    @classmethod
    def of(cls, assets: list[Asset], poses: list[np.ndarray]) -> Obstacles:
        """The cylinders of assets at their (4, 4) world poses, about their origins."""
        out = cls.none()
        for asset, T in zip(assets, poses):
            hull = _hull(asset) @ T[:3, :3].T
            out = out.add(T[:2, 3], _footprint(hull), T[2, 3] + hull[:, 2].max())
        return out

    def add(self, xy: np.ndarray, radius: float, top: float) -> Obstacles:
        return Obstacles(np.vstack([self.xy, xy]), np.append(self.radius, radius),
                         np.append(self.top, top))


def upright_poses(assets: list[Asset], inner_half: np.ndarray, rng: np.random.Generator,
                  obstacles: Obstacles | None = None, gap: float = 0.01,
                  clearance: float = 0.002) -> np.ndarray:
    """(N, 4, 4) start poses: each asset on its base, turned by a random yaw, at the lowest of
    PLACE_TRIES random (x, y) (its footprint within 0.8 of the floor's ``inner_half`` (2,)
    half size) at which its collision hull clears the support by ``clearance`` and the
    cylinders of ``obstacles`` and of the assets placed before it by ``gap``: beside them
    where there is room, else on top of them, to fall and settle."""
    obstacles = obstacles or Obstacles.none()
    poses = []
    for asset in assets:
        yaw = rng.uniform(0.0, 2 * np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ base_pose(asset)[:3, :3]
        hull = _hull(asset) @ R.T
        r, low, high = _footprint(hull), hull[:, 2].min(), hull[:, 2].max()
        half = np.maximum(inner_half - r, 0.0) * 0.8
        xy = rng.uniform(-half, half, size=(PLACE_TRIES, 2))
        d = np.linalg.norm(xy[:, None, :] - obstacles.xy[None], axis=2)
        over = d < r + obstacles.radius + gap
        z = np.max(np.where(over, obstacles.top + gap, 0.0), axis=1, initial=clearance) - low
        best = int(np.argmin(z))
        T = np.eye(4)
        T[:3, :3], T[:2, 3], T[2, 3] = R, xy[best], z[best]
        poses.append(T)
        obstacles = obstacles.add(xy[best], r, z[best] + high)
    return np.stack(poses)


def _hull(asset: Asset) -> np.ndarray:
    """(V, 3) vertices of the asset's collision pieces, object frame."""
    return np.vstack(asset.collision)


def _footprint(points: np.ndarray) -> float:
    """Largest horizontal distance of (V, 3) points from the vertical axis through the origin."""
    return float(np.linalg.norm(points[:, :2], axis=1).max())
