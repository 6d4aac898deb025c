"""Lines of occluder poses across a target's line of sight: ``pose(s)`` for offsets s.

Occlusion control places an occluder for one view and slides it by s (metres) across the line
from the camera to the target: s = 0 is centred on it, at |s| = ``reach`` it no longer overlaps
the target. Two kinds (``Placement``):

- ``RestingLine``: in one of its stable poses on the support, between the target and the camera;
- ``FloatingLine``: in mid-air at a depth between camera and target, in any orientation.

Poses are (4, 4) object to world; T_world_cam (4, 4) is the camera pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from sim.asset_geometry import footprint_radius, radius, resting_poses
from sim.assets import Asset
from sim.geometry import transform_points
from sim.occlusion_request import Placement


class OccluderLine(Protocol):
    """Poses of one occluder along a line across the line of sight."""

    placement: Placement
    reach: float

    def pose(self, s: float) -> np.ndarray: ...


@dataclass(frozen=True)
class RestingLine:
    """``rest`` (4, 4) is a stable pose with its footprint at the origin; the occluder stands at
    ``ground + s * across`` (2,) on the support."""

    rest: np.ndarray
    ground: np.ndarray
    across: np.ndarray
    reach: float
    placement: Placement = "resting"

    def pose(self, s: float) -> np.ndarray:
        P = self.rest.copy()
        P[:2, 3] += self.ground + s * self.across
        return P


@dataclass(frozen=True)
class FloatingLine:
    """Orientation ``R`` (3, 3) in the camera frame, centre ``on_ray + s * across`` (3,) in the
    camera frame of ``T_world_cam``."""

    T_world_cam: np.ndarray
    R: np.ndarray
    on_ray: np.ndarray
    across: np.ndarray
    reach: float
    placement: Placement = "floating"

    def pose(self, s: float) -> np.ndarray:
        P = np.eye(4)
        P[:3, :3], P[:3, 3] = self.R, self.on_ray + s * self.across
        return self.T_world_cam @ P


def resting_line(asset: Asset, target: Asset, target_pose: np.ndarray,
                 T_world_cam: np.ndarray, rng: np.random.Generator) -> RestingLine | None:
    """A random stable pose and yaw of ``asset`` on the support, between the target (at
    ``target_pose``) and the camera; None when the camera is straight above the target."""
    centre = target_pose[:3, 3]
    towards = (T_world_cam[:3, 3] - centre)[:2]
    if np.linalg.norm(towards) < 1e-6:
        return None
    towards /= np.linalg.norm(towards)
    across = np.array([-towards[1], towards[0]])
    poses, probs = resting_poses(asset)
    rest = poses[rng.choice(len(poses), p=probs)]
    yaw = np.eye(4)
    yaw[:3, :3] = Rotation.from_euler("z", rng.uniform(0, 2 * np.pi)).as_matrix()
    rest = yaw @ rest
    # as near the target as the footprints allow: the line of sight rises with the distance
    # from the target, and the occluder must reach it (collisions are checked)
    ground = centre[:2] + towards * rng.uniform(0.6, 1.0) * (
        footprint_radius(target, target_pose) + footprint_radius(asset, rest))
    return RestingLine(rest, ground, across, radius(target) + radius(asset) + 0.02)


def floating_line(asset: Asset, target: Asset, target_pose: np.ndarray,
                  T_world_cam: np.ndarray, rng: np.random.Generator) -> FloatingLine | None:
    """A random orientation of ``asset`` in mid-air, at a depth that lets it cover the target
    but keeps it clear of target and camera; None when there is no such depth."""
    c = transform_points(target_pose[:3, 3], np.linalg.inv(T_world_cam))
    D = float(np.linalg.norm(c))
    r_t, r_o = radius(target), radius(asset)
    depth = min(D * r_o / (1.2 * r_t), D - r_t - r_o - 0.02)
    if depth < 0.15:
        return None
    ray = c / D
    across = np.cross(ray, rng.normal(size=3))
    across /= np.linalg.norm(across)
    R = Rotation.random(random_state=rng).as_matrix()
    return FloatingLine(T_world_cam, R, ray * depth, across, 1.5 * (r_t * depth / D + r_o))
