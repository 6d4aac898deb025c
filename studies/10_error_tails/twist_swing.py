"""The swing-twist split of a rotation error about an object axis: how much of a miss is a turn
about the axis (a shape nearly round about it leaves that turn open) and how much a tilt of
the axis itself. Rotations (3, 3), angles in degrees."""

from __future__ import annotations

import numpy as np
import torch

from learn.rotations import rotmat_to_quat
from sim.core.checks import check_shape


def twist_swing_deg(R_pred: np.ndarray, R_true: np.ndarray, axis: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(B,) twist and (B,) swing, degrees in [0, 180], of the errors of (B, 3, 3) rotations
    R_pred against R_true about the object-frame unit ``axis`` (3,): the error in the object
    frame, E = R_true^T R_pred, split as E = S T (the swing-twist decomposition), T a turn
    about ``axis``, S a turn about an axis perpendicular to it. The swing is the angle between
    ``axis`` and E ``axis``; the twist is 2 atan2(|v . axis|, w) of E's unit quaternion (w, v),
    w >= 0. A turn about ``axis`` alone is all twist, one about a perpendicular axis all swing;
    the error e, twist t and swing s obey cos(e/2) = cos(t/2) cos(s/2). At a swing of 180
    degrees the split is not unique and the twist is arbitrary."""
    check_shape(R_pred, "R_pred", (None, 3, 3))
    check_shape(R_true, "R_true", (len(R_pred), 3, 3))
    a = np.asarray(axis, dtype=float)
    check_shape(a, "axis", (3,))
    if not np.linalg.norm(a) > 0:
        raise ValueError(f"axis: expected a non-zero (3,) vector, got {a.tolist()}")
    a = a / np.linalg.norm(a)
    E = np.swapaxes(np.asarray(R_true, float), -1, -2) @ np.asarray(R_pred, float)
    q = rotmat_to_quat(torch.as_tensor(E)).numpy()
    twist = 2 * np.arctan2(np.abs(q[:, 1:] @ a), q[:, 0])
    swing = np.arccos(np.clip((E @ a) @ a, -1.0, 1.0))
    return np.degrees(twist), np.degrees(swing)
