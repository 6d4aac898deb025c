"""Pose error metrics: rotation error (plain and symmetry-aware), ADD and ADD-S with the
YCB-Video toolbox's area under the accuracy curve (VOCap, up to 10 cm), translation error, and
accuracy-versus-threshold curves. A miss (no pose) is an infinite error: below no threshold.

Poses are (4, 4) object-to-camera, metres; angles in degrees.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.spatial import cKDTree

from learn.rotations import geodesic_distance, symmetric_geodesic_distance
from sim.core.geometry import transform_points

ADD_MAX = 0.10  # metres: the toolbox's largest ADD threshold


def rotation_error_deg(R_pred: np.ndarray, R_true: np.ndarray, symmetry: dict | None = None
                       ) -> np.ndarray:
    """(B,) degrees between (B, 3, 3) rotations; with ``symmetry`` (Symmetry.to_json()), the
    minimum over the object's symmetry group."""
    a = torch.as_tensor(R_pred, dtype=torch.float64)
    b = torch.as_tensor(R_true, dtype=torch.float64)
    if symmetry is None:
        rad = geodesic_distance(a, b)
    else:
        axis = symmetry.get("axis")
        rad = symmetric_geodesic_distance(a, b, torch.tensor(symmetry["discrete"]),
                                          None if axis is None else torch.tensor(axis))
    return np.degrees(rad.numpy())


def add(points: np.ndarray, T_pred: np.ndarray, T_true: np.ndarray) -> float:
    """Mean distance (m) between the model points at the two poses (point i to point i)."""
    return float(np.linalg.norm(transform_points(points, T_pred)
                                - transform_points(points, T_true), axis=1).mean())


def adds(points: np.ndarray, T_pred: np.ndarray, T_true: np.ndarray) -> float:
    """Mean distance (m) from each model point at the true pose to the nearest model point at
    the predicted pose (KD-tree), the symmetric variant of ADD."""
    tree = cKDTree(transform_points(points, T_pred))
    return float(tree.query(transform_points(points, T_true))[0].mean())


def vocap_auc(errors: np.ndarray, max_threshold: float) -> float:
    """The YCB-Video toolbox's area under the accuracy curve up to ``max_threshold``
    (``VOCap`` in YCB_Video_toolbox/plot_accuracy_keyframe.m; a miss is ``inf`` there, in
    evaluate_poses_keyframe.m), normalised to [0, 1].

    As the toolbox computes it: errors above the cap (and misses, given as ``inf``) become
    infinite; the rest are sorted, d_1 <= ... <= d_m, with accuracy k / n at d_k (n counts
    every error, misses included); the steps are padded, ``mrec = [0, d, cap]``,
    ``mpre = [0, k / n, m / n]`` (made non-decreasing) and summed over the points where
    ``mrec`` changes: sum((mrec[i] - mrec[i-1]) * mpre[i]) / cap. Each step (d_{k-1}, d_k]
    is credited with the accuracy k / n reached at its right end, so the result exceeds the
    exact integral, mean(max(0, cap - e)) / cap, by d_m / (n cap) <= 1 / n. NaN for no errors;
    0 when every error is above the cap (where the toolbox's unguarded version fails)."""
    e = np.asarray(errors, float)
    n = len(e)
    if n == 0:
        return math.nan
    d = np.sort(e[np.isfinite(e) & (e <= max_threshold)])
    if len(d) == 0:
        return 0.0
    mrec = np.concatenate([[0.0], d, [max_threshold]])
    accuracy = np.arange(1, len(d) + 1) / n
    mpre = np.maximum.accumulate(np.concatenate([[0.0], accuracy, accuracy[-1:]]))
    i = np.flatnonzero(mrec[1:] != mrec[:-1]) + 1
    return float(np.sum((mrec[i] - mrec[i - 1]) * mpre[i]) / max_threshold)


def accuracy_curve(errors: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Fraction of ``errors`` below each threshold (same units; ``inf`` = a miss, below none)."""
    errors = np.sort(np.asarray(errors, float))
    return np.searchsorted(errors, thresholds, side="left") / max(1, len(errors))
