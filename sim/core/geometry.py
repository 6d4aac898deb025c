"""Rigid transforms of points, back-projection of depth pixels and the distance of points from a
triangle surface: the one copy of each.

Conventions (docs/design.md): metres; a pose T (4, 4) maps frame A to frame B as
``x_B = R @ x_A + t``; pixels (u, v) are centred at integer coordinates (OpenCV).
"""

from __future__ import annotations

import numpy as np

from sim.core.checks import check_shape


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


def surface_distance(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Exact unsigned distance of each point from a triangle surface.

    vertices : (V, 3) float.  faces : (F, 3) int, vertex indices.  points : (N, 3) float.
    Returns (N,) float, in the units of the input.

    Each point is first measured against the 8 faces with the nearest centroids (an upper
    bound u); then against every face whose bounding sphere about its centroid comes within u
    (no other face can be closer), so the result is exact without comparing all pairs.
    """
    from scipy.spatial import cKDTree

    vertices, faces, points = (np.asarray(vertices, float), np.asarray(faces),
                               np.asarray(points, float))
    check_shape(vertices, "vertices", (None, 3))
    check_shape(faces, "faces", (None, 3))
    check_shape(points, "points", (None, 3))
    tri = vertices[faces]
    centre = tri.mean(axis=1)
    reach = np.linalg.norm(tri - centre[:, None], axis=2).max(axis=1)  # (F,) sphere radii
    tree = cKDTree(centre)
    _, near = tree.query(points, k=min(8, len(tri)))
    near = near.reshape(len(points), -1)
    bound = _point_triangle_distance(points[:, None], tri[near]).min(axis=1)
    lists = tree.query_ball_point(points, bound + reach.max() + 1e-12)
    owner = np.repeat(np.arange(len(points)), [len(c) for c in lists])
    face = np.concatenate([np.asarray(c, np.intp) for c in lists])
    close = np.linalg.norm(points[owner] - centre[face], axis=1) - reach[face] <= bound[owner]
    owner, face = owner[close], face[close]
    out = bound.copy()
    for lo in range(0, len(owner), _PAIRS_PER_CHUNK):  # memory: a few arrays of a chunk
        o, f = owner[lo:lo + _PAIRS_PER_CHUNK], face[lo:lo + _PAIRS_PER_CHUNK]
        np.minimum.at(out, o, _point_triangle_distance(points[o], tri[f]))
    return out


_PAIRS_PER_CHUNK = 200_000


def _point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance of points p (..., 3) from triangles tri (..., 3, 3), broadcast: the distance to
    the plane where p projects inside the triangle, else to the nearest edge."""
    a, b, c = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    normal = np.cross(b - a, c - a)
    area2 = np.linalg.norm(normal, axis=-1)
    unit = normal / np.where(area2 > 0, area2, 1.0)[..., None]
    height = np.sum((p - a) * unit, axis=-1)
    foot = p - height[..., None] * unit
    inside = area2 > 0
    for u, v in ((a, b), (b, c), (c, a)):  # the foot on the inner side of every edge
        inside &= np.sum(np.cross(v - u, foot - u) * normal, axis=-1) >= 0
    edges = np.minimum.reduce([_point_segment_distance(p, u, v)
                               for u, v in ((a, b), (b, c), (c, a))])
    return np.where(inside, np.abs(height), edges)


def _point_segment_distance(p: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    d = v - u
    length2 = np.sum(d * d, axis=-1)
    t = np.clip(np.sum((p - u) * d, axis=-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - u - t[..., None] * d, axis=-1)
