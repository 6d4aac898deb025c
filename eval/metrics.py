"""Pose error metrics: rotation error (plain and symmetry-aware), ADD and ADD-S with their
areas under the accuracy curve up to 10 cm (as the YCB-Video toolbox reports them), translation
error, and accuracy-versus-threshold curves.

Poses are (4, 4) object-to-camera, metres; angles in degrees.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.spatial import cKDTree

from learn.rotations import geodesic_distance, symmetric_geodesic_distance
from sim.geometry import transform_points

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


def area_under_accuracy(errors: np.ndarray, max_threshold: float) -> float:
    """Area under the curve "fraction of errors below t" for t in [0, max_threshold],
    normalised to [0, 1]. Since the integral of [e < t] over t is max(0, max - e), this is
    mean(max(0, max - e)) / max: the same area the YCB-Video toolbox's VOCap computes from its
    sorted distances (NaN for no errors)."""
    errors = np.asarray(errors, float)
    if len(errors) == 0:
        return math.nan
    return float(np.mean(np.clip(max_threshold - errors, 0, None)) / max_threshold)


def accuracy_curve(errors: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Fraction of ``errors`` below each threshold (same units)."""
    errors = np.sort(np.asarray(errors, float))
    return np.searchsorted(errors, thresholds, side="left") / max(1, len(errors))
