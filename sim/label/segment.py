"""An object's real points: the valid depth inside its rough box, less the support plane and
what lies far in front of or behind the object.

The support plane is fitted once a frame, by RANSAC over the lower half of the image (where the
table or floor the objects stand on is), and kept with the annotation: the realism benchmark
renders it as the scene's support.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.core.geometry import backproject
from sim.label.frames import Box, RealFrame

PLANE_INLIER = 0.008  # metres: a point this near the support plane is the support's
RANSAC_TRIES = 400
PLANE_SAMPLES = 20000  # points of the lower half a plane is scored on


@dataclass(frozen=True)
class Plane:
    """The plane n . x = d (camera frame, metres), n a unit normal pointing to the camera."""

    normal: np.ndarray
    offset: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points -> (N,) signed distance (metres), positive on the camera's side."""
        return points @ self.normal - self.offset

    def to_json(self) -> dict:
        return {"normal": [float(x) for x in self.normal], "offset": float(self.offset)}


def frame_points(frame: RealFrame, mask: np.ndarray) -> np.ndarray:
    """(P, 3) float32 camera-frame points (metres) of the masked pixels with depth."""
    return backproject(frame.depth, frame.camera.K, mask & (frame.depth > 0))


def support_plane(frame: RealFrame, seed: int = 0) -> Plane:
    """The plane with the most points of the image's lower half within PLANE_INLIER, refined by
    least squares on its inliers (RANSAC, Fischler and Bolles 1981)."""
    rng = np.random.default_rng(seed)
    lower = np.zeros(frame.depth.shape, bool)
    lower[frame.depth.shape[0] // 2:] = True
    points = frame_points(frame, lower).astype(np.float64)
    points = points[rng.choice(len(points), min(len(points), PLANE_SAMPLES), replace=False)]
    triples = points[rng.integers(0, len(points), (RANSAC_TRIES, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    keep = norm > 1e-9
    normals = normals[keep] / norm[keep, None]
    offsets = np.einsum("ij,ij->i", normals, triples[keep, 0])
    counts = (np.abs(points @ normals.T - offsets) < PLANE_INLIER).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = points[np.abs(points @ normals[best] - offsets[best]) < PLANE_INLIER]
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre)[2][-1]
    if normal @ centre > 0:  # the camera (origin) on the positive side
        normal = -normal
    return Plane(normal, float(normal @ centre))


def box_mask(shape: tuple[int, int], box: Box) -> np.ndarray:
    """(H, W) bool, True inside the box [x0, x1) x [y0, y1)."""
    mask = np.zeros(shape, bool)
    x0, y0, x1, y1 = box
    mask[y0:y1, x0:x1] = True
    return mask


def object_segment(frame: RealFrame, box: Box, plane: Plane, diameter: float) -> np.ndarray:
    """(H, W) bool: the box's pixels with depth that are above the support plane (by more than
    PLANE_INLIER) and within ``diameter`` (metres) of the median depth of the box's central
    half, where the object is."""
    depth = frame.depth
    mask = box_mask(depth.shape, box) & (depth > 0)
    v, u = np.nonzero(mask)
    points = backproject(depth, frame.camera.K, mask)
    above = plane.height(points) > PLANE_INLIER
    x0, y0, x1, y1 = box
    central = ((np.abs(u - (x0 + x1) / 2) < (x1 - x0) / 4)
               & (np.abs(v - (y0 + y1) / 2) < (y1 - y0) / 4) & above)
    z = points[:, 2]
    z_mid = np.median(z[central]) if central.any() else np.median(z[above])
    keep = above & (np.abs(z - z_mid) < diameter)
    segment = np.zeros(depth.shape, bool)
    segment[v[keep], u[keep]] = True
    return segment
