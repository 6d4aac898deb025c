"""Rotations in torch, batched, float32 and float64, stable at angle 0 and near pi.

Shapes: rotation vectors (axis-angle, angle = norm in [0, pi]) are (..., 3); rotation matrices
(..., 3, 3); quaternions (..., 4) as (w, x, y, z). Angles in radians.

- ``rotvec_to_rotmat``: the exponential map (Rodrigues), Taylor expansions near 0;
- ``rotmat_to_rotvec``: the logarithmic map through a quaternion (Shepperd's method, then
  ``2 atan2(|v|, w)``), accurate at 0 and up to pi;
- ``geodesic_distance``: the angle of R1 R2^T as 2 asin(|R1 - R2|_F / (2 sqrt 2)), which has
  no infinite slope inside (0, pi); at 0 and pi its gradient is kept finite;
- ``symmetric_geodesic_distance``: the minimum over an object's symmetry group.

Every public function checks its inputs' shapes first: a (5, 4) tensor given for rotation
vectors raises ``ValueError("rotvec: expected (..., 3), got (5, 4)")``.
"""

from __future__ import annotations

import math

import torch

from sim.core.checks import check_shape

_SMALL = 1e-4  # below this angle, Taylor expansions


def hat(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) skew-symmetric matrices with hat(v) @ w = v x w."""
    check_shape(v, "v", (..., 3))
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], dim=-1).reshape(*v.shape, 3)


def rotvec_to_rotmat(rotvec: torch.Tensor) -> torch.Tensor:
    """Exponential map: (..., 3) rotation vectors -> (..., 3, 3) rotation matrices."""
    check_shape(rotvec, "rotvec", (..., 3))
    theta2 = (rotvec * rotvec).sum(-1, keepdim=True)[..., None]  # (..., 1, 1)
    small = theta2 < _SMALL**2
    theta2_safe = torch.where(small, torch.ones_like(theta2), theta2)
    theta = theta2_safe.sqrt()
    a = torch.where(small, 1 - theta2 / 6 + theta2**2 / 120, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24 + theta2**2 / 720,
                    (1 - torch.cos(theta)) / theta2_safe)
    K = hat(rotvec)
    eye = torch.eye(3, dtype=rotvec.dtype, device=rotvec.device).expand_as(K)
    return eye + a * K + b * (K @ K)


def rotmat_to_quat(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 4) unit quaternions (w, x, y, z), w >= 0 (Shepperd's method)."""
    check_shape(R, "R", (..., 3, 3))
    m = R
    t = [1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
         1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
         1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
         1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]]
    t = torch.stack(t, -1)
    choice = t.argmax(-1)
    s = 2 * t.clamp_min(1e-12).sqrt()  # 4 x the chosen component
    d = [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]]
    p = [m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]]
    candidates = torch.stack([
        torch.stack([s[..., 0] / 4, d[0] / s[..., 0], d[1] / s[..., 0], d[2] / s[..., 0]], -1),
        torch.stack([d[0] / s[..., 1], s[..., 1] / 4, p[0] / s[..., 1], p[1] / s[..., 1]], -1),
        torch.stack([d[1] / s[..., 2], p[0] / s[..., 2], s[..., 2] / 4, p[2] / s[..., 2]], -1),
        torch.stack([d[2] / s[..., 3], p[1] / s[..., 3], p[2] / s[..., 3], s[..., 3] / 4], -1),
    ], -2)  # (..., 4 choices, 4)
    q = torch.gather(candidates, -2, choice[..., None, None].expand(*choice.shape, 1, 4))[..., 0, :]
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def quat_to_rotvec(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) unit quaternions (w, x, y, z) -> (..., 3) rotation vectors, angle in [0, pi]."""
    check_shape(q, "q", (..., 4))
    q = torch.where(q[..., :1] < 0, -q, q)
    w, v = q[..., :1], q[..., 1:]
    s2 = (v * v).sum(-1, keepdim=True)
    small = s2 < _SMALL**2
    s = torch.where(small, torch.ones_like(s2), s2).sqrt()
    factor = torch.where(small, 2 / w - 2 * s2 / (3 * w**3), 2 * torch.atan2(s, w) / s)
    return factor * v


def rotmat_to_rotvec(R: torch.Tensor) -> torch.Tensor:
    """Logarithmic map: (..., 3, 3) rotation matrices -> (..., 3) rotation vectors."""
    return quat_to_rotvec(rotmat_to_quat(R))


def geodesic_distance(R1: torch.Tensor, R2: torch.Tensor) -> torch.Tensor:
    """(...,) angle in [0, pi] of R1 R2^T, for (..., 3, 3) rotations (batch axes broadcast)."""
    check_shape(R1, "R1", (..., 3, 3))
    check_shape(R2, "R2", (..., 3, 3))
    sq = ((R1 - R2) ** 2).sum((-1, -2))
    # exactly 0 for equal rotations; the clamp only keeps sqrt's slope finite at 0 (where the
    # gradient is then 0), for no value a rotation difference can take
    tiny = torch.finfo(sq.dtype).tiny
    chord = torch.where(sq > 0, sq.clamp_min(tiny).sqrt(), torch.zeros_like(sq)) / (
        2 * math.sqrt(2))
    # the margin below 1 is the dtype's: 1 - 1e-12 rounds to 1 in float32, where asin's slope
    # is infinite (the gradient at an error of exactly pi would be NaN)
    return 2 * torch.asin(chord.clamp(0.0, 1.0 - torch.finfo(chord.dtype).eps))


def symmetric_geodesic_distance(R_pred: torch.Tensor, R_true: torch.Tensor,
                                discrete: torch.Tensor,
                                axis: torch.Tensor | None = None) -> torch.Tensor:
    """(...,) smallest angle between R_pred and R_true S over the symmetry group S.

    discrete : (G, 3, 3) group elements (identity included), object frame.
    axis : (3,) continuous symmetry axis or None. With an axis, rotations about it are free:
        the distance is the angle between the predicted and the true axis directions in the
        camera frame, minimised over the discrete elements.
    """
    check_shape(R_pred, "R_pred", (..., 3, 3))
    check_shape(R_true, "R_true", (..., 3, 3))
    check_shape(discrete, "discrete", (None, 3, 3))
    if axis is not None:
        check_shape(axis, "axis", (3,))
    discrete = discrete.to(R_true)
    candidates = R_true[..., None, :, :] @ discrete  # (..., G, 3, 3)
    if axis is None:
        return geodesic_distance(R_pred[..., None, :, :], candidates).min(-1).values
    a = axis.to(R_true) / axis.norm()
    pred_axis = (R_pred @ a)[..., None, :]  # (..., 1, 3)
    true_axis = candidates @ a  # (..., G, 3)
    cross = torch.linalg.cross(pred_axis.expand_as(true_axis), true_axis).norm(dim=-1)
    dot = (pred_axis * true_axis).sum(-1)
    return torch.atan2(cross, dot).min(-1).values


def rotation_6d_to_rotmat(x: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3): Gram-Schmidt on two 3-vectors (Zhou et al., 2019).

    ValueError when a first vector, or the part of a second one orthogonal to it, is shorter
    than MIN_6D_NORM: no rotation is defined by it (dividing by a clamped norm would return a
    matrix that is not one)."""
    check_shape(x, "x", (..., 6))
    a, b = x[..., :3], x[..., 3:]
    a_norm = a.norm(dim=-1, keepdim=True)
    _check_6d_norm(a_norm, "its first 3-vector")
    e1 = a / a_norm
    b = b - (e1 * b).sum(-1, keepdim=True) * e1
    b_norm = b.norm(dim=-1, keepdim=True)
    _check_6d_norm(b_norm, "its second 3-vector, orthogonal to the first,")
    e2 = b / b_norm
    e3 = torch.linalg.cross(e1, e2)
    return torch.stack([e1, e2, e3], dim=-1)


#: the shortest vectors rotation_6d_to_rotmat orthonormalises
MIN_6D_NORM = 1e-8


def _check_6d_norm(norm: torch.Tensor, what: str) -> None:
    if norm.numel() and bool((norm < MIN_6D_NORM).any()):
        raise ValueError(f"x: 6D rotation with {what} of norm {float(norm.min()):.3g} "
                         f"(expected >= {MIN_6D_NORM:g})")
