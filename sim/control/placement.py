"""Lines of occluder poses across a target's line of sight: ``pose(s)`` for offsets s.

Occlusion control places an occluder for one view and slides it by s (metres) across the line
from the camera to the target: s = 0 is centred on it, at |s| = ``reach`` it no longer overlaps
the target. Two kinds (``Placement``):

- ``resting_line``: in one of its stable poses on the support, between target and camera;
- ``floating_line``: in mid-air at a depth between camera and target, in any orientation.

Poses are (4, 4) object to world; T_world_cam (4, 4) is the camera pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from sim.assets import Asset
from sim.assets.extent import footprint_radius, radius, resting_poses
from sim.control.request import Placement
from sim.core.geometry import transform_points


@dataclass(frozen=True)
class OccluderLine:
    """Poses of one occluder along a line across the line of sight.

    pose(s) = ``frame`` @ ``base`` with base's translation moved by ``start + s * across``
    (their first 2 or 3 axes): resting, ``base`` is a stable pose with its footprint at the
    origin, the line lies on the support (2,) and ``frame`` is None (world); floating, ``base``
    is an orientation, the line (3,) lies in the camera frame and ``frame`` is T_world_cam.
    """

    placement: Placement
    base: np.ndarray
    start: np.ndarray
    across: np.ndarray
    reach: float
    frame: np.ndarray | None = None

    def pose(self, s: float) -> np.ndarray:
        P = self.base.copy()
        P[:len(self.start), 3] += self.start + s * self.across
        return P if self.frame is None else self.frame @ P


def resting_line(asset: Asset, target: Asset, target_pose: np.ndarray,
                   T_world_cam: np.ndarray, rng: np.random.Generator) -> OccluderLine | None:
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
    return OccluderLine("resting", rest, ground, across, radius(target) + radius(asset) + 0.02)


def floating_line(asset: Asset, target: Asset, target_pose: np.ndarray,
                  T_world_cam: np.ndarray, rng: np.random.Generator) -> OccluderLine | None:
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
    base = np.eye(4)
    base[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    return OccluderLine("floating", base, ray * depth, across, 1.5 * (r_t * depth / D + r_o),
                        frame=T_world_cam)
