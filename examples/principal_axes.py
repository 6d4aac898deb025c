"""A rotation regressor without learning: align the segment's principal axes to the model's.

    eval-run --model examples.principal_axes:factory --data DIR --object drill

The covariance of a point set has three orthogonal eigenvectors; for the model points (object
frame) and for a segment (camera frame) they give two frames A_model and A_segment (columns
sorted by decreasing variance, right-handed). A rotation taking one to the other is
R = A_segment D A_model^T, where D flips the signs of two axes or none: four proper choices,
as an eigenvector's sign is arbitrary. Each is scored by how well it lays the segment onto
the model, the mean distance from each segment point, taken into the object frame by R^T, to
its nearest model point, and the best is kept. A visible surface is only part of the object,
so its axes are those of the whole object only roughly: this is a reference row, not a method.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: the proper sign flips of the three axes
FLIPS = [np.diag(d) for d in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))]


def principal_axes(points: np.ndarray) -> np.ndarray:
    """(3, 3) columns: the principal axes of (P, 3) points by decreasing variance, with
    det +1."""
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)  # increasing eigenvalues
    axes = vectors[:, ::-1]
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return axes


def factory(object_name: str, model_points: np.ndarray):
    """predict(segments) for one object: ``model_points`` (N, 3) metres in its frame."""
    model = np.asarray(model_points, float)
    model_axes = principal_axes(model)
    tree = cKDTree(model)

    def rotation(segment: np.ndarray) -> np.ndarray:
        if len(segment) < 3:
            return np.eye(3)
        segment_axes = principal_axes(segment)
        candidates = [segment_axes @ D @ model_axes.T for D in FLIPS]
        # x_obj = R^T x_cam: the segment's points are camera-frame, translation removed
        fit = [tree.query(segment @ R)[0].mean() for R in candidates]
        return candidates[int(np.argmin(fit))]

    def predict(segments: list[np.ndarray]) -> np.ndarray:
        return np.stack([rotation(np.asarray(s, float)) for s in segments]).reshape(-1, 3, 3)

    return predict
