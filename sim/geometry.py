"""Rigid transforms of points and back-projection of depth pixels: the one copy of each.

Conventions (docs/design.md): metres; a pose T (4, 4) maps frame A to frame B as
``x_B = R @ x_A + t``; pixels (u, v) are centred at integer coordinates (OpenCV).
"""

from __future__ import annotations

import numpy as np

from sim.shapes import check_shape


def transform_points(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Points moved by a rigid transform: ``points @ R.T + t``.

    points : (..., 3) float.  T : (4, 4) rigid transform, or (3, 3) rotation (no translation).
    Returns (..., 3) float.
    """
    check_shape(points, "points", (..., 3))
    T = np.asarray(T)
    if T.shape == (3, 3):
        return points @ T.T
    check_shape(T, "T", (4, 4))
    return points @ T[:3, :3].T + T[:3, 3]


def backproject(depth: np.ndarray, K: np.ndarray, mask: np.ndarray,
                depth_scale: float = 1.0) -> np.ndarray:
    """Camera-frame points of the masked pixels of a z-depth image, in row-major pixel order.

    depth : (H, W) z-depth, metres = value * ``depth_scale`` (1 for a depth in metres; the
    shards' 1e-4 for their uint16 depth, scaled at the masked pixels only).
    K : (3, 3) intrinsics.  mask : (H, W) bool.
    Returns (P, 3) float32, P = the number of masked pixels.
    """
    check_shape(depth, "depth", (None, None))
    check_shape(K, "K", (3, 3))
    check_shape(mask, "mask", depth.shape)
    v, u = np.nonzero(mask)
    z = depth[v, u].astype(np.float64) * depth_scale
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    return np.stack([x, y, z], axis=1).astype(np.float32)
