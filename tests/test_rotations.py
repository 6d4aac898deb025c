"""learn.rotations against scipy, gradchecks at the hard angles, symmetry-aware distance."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from learn.rotations import (
    geodesic_distance,
    rotation_6d_to_rotmat,
    rotmat_to_rotvec,
    rotvec_to_rotmat,
    symmetric_geodesic_distance,
)
from sim.assets import builtin_asset


def random_rotvecs(n: int, seed: int = 0) -> np.ndarray:
    return Rotation.random(n, random_state=seed).as_rotvec()


def test_exp_and_log_match_scipy_on_10000_rotations():
    r = random_rotvecs(10_000)
    R = rotvec_to_rotmat(torch.from_numpy(r))
    np.testing.assert_allclose(R.numpy(), Rotation.from_rotvec(r).as_matrix(), atol=1e-12)
    back = rotmat_to_rotvec(R).numpy()
    # compare as rotations: the angle between them, float64 within 1e-6 rad
    err = (Rotation.from_rotvec(back) * Rotation.from_rotvec(r).inv()).magnitude()
    assert err.max() < 1e-6
    np.testing.assert_allclose(back, r, atol=1e-6)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, np.pi - 1e-3, np.pi - 1e-6])
def test_log_is_accurate_at_hard_angles(angle):
    axis = np.array([0.3, -0.5, 0.81])
    r = axis / np.linalg.norm(axis) * angle
    back = rotmat_to_rotvec(torch.from_numpy(Rotation.from_rotvec(r).as_matrix())).numpy()
    np.testing.assert_allclose(back, r, atol=1e-9 if angle < 1 else 1e-6)


def test_float32_works():
    r = torch.from_numpy(random_rotvecs(100)).float()
    R = rotvec_to_rotmat(r)
    assert R.dtype == torch.float32
    assert (geodesic_distance(R, rotvec_to_rotmat(rotmat_to_rotvec(R))) < 1e-3).all()


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 1.3, 2.9, np.pi - 1e-6])
def test_gradcheck_exp_and_log(angle):
    axis = torch.tensor([0.48, -0.6, 0.64], dtype=torch.float64)
    r = (axis / axis.norm() * angle).requires_grad_()
    assert torch.autograd.gradcheck(rotvec_to_rotmat, (r,), eps=1e-8, atol=1e-6)
    R = rotvec_to_rotmat(axis / axis.norm() * angle).detach()
    # perturb in the tangent space: log(R exp(w)) is smooth in w at the given R
    w = torch.zeros(3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda w: rotmat_to_rotvec(R @ rotvec_to_rotmat(w)), (w,),
                                    eps=1e-8, atol=1e-5)


def test_gradcheck_geodesic_inside_and_finite_at_the_kinks():
    rng = np.random.default_rng(0)
    for angle in np.linspace(1e-3, np.pi - 1e-3, 7):
        axis = rng.normal(size=3)
        R2 = torch.from_numpy(Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle)
                              .as_matrix())
        r = torch.zeros(3, dtype=torch.float64, requires_grad=True)
        assert torch.autograd.gradcheck(
            lambda r, R2=R2: geodesic_distance(rotvec_to_rotmat(r), R2), (r,), eps=1e-7, atol=1e-5)
    for R2 in (torch.eye(3, dtype=torch.float64), torch.diag(torch.tensor([1.0, -1, -1]))
               .double()):
        r = torch.zeros(3, dtype=torch.float64, requires_grad=True)
        geodesic_distance(rotvec_to_rotmat(r), R2).backward()
        assert torch.isfinite(r.grad).all()


def test_geodesic_distance_is_the_relative_angle():
    a, b = random_rotvecs(500, 1), random_rotvecs(500, 2)
    d = geodesic_distance(rotvec_to_rotmat(torch.from_numpy(a)),
                          rotvec_to_rotmat(torch.from_numpy(b))).numpy()
    expected = (Rotation.from_rotvec(a) * Rotation.from_rotvec(b).inv()).magnitude()
    np.testing.assert_allclose(d, expected, atol=1e-7)


def test_symmetric_distance_over_the_clamp_group():
    group = torch.from_numpy(builtin_asset("052_extra_large_clamp").symmetry.discrete)
    R = rotvec_to_rotmat(torch.from_numpy(random_rotvecs(50)))
    flipped = R @ group[1]
    assert symmetric_geodesic_distance(flipped, R, group).max() < 1e-6
    assert geodesic_distance(flipped, R).min() > 3.1  # a half turn without the symmetry
    other = rotvec_to_rotmat(torch.from_numpy(random_rotvecs(50, 5)))
    sym = symmetric_geodesic_distance(other, R, group)
    brute = torch.stack([geodesic_distance(other, R @ g) for g in group]).min(0).values
    np.testing.assert_allclose(sym.numpy(), brute.numpy(), atol=1e-9)


def test_continuous_symmetry_ignores_rotation_about_the_axis():
    axis = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    R = rotvec_to_rotmat(torch.from_numpy(random_rotvecs(20)))
    spun = R @ rotvec_to_rotmat(torch.tensor([0.0, 0.0, 1.234], dtype=torch.float64))
    assert symmetric_geodesic_distance(spun, R, torch.eye(3)[None].double(), axis).max() < 1e-7
    tilt = R @ rotvec_to_rotmat(torch.tensor([0.3, 0.0, 0.0], dtype=torch.float64))
    np.testing.assert_allclose(
        symmetric_geodesic_distance(tilt, R, torch.eye(3)[None].double(), axis).numpy(), 0.3,
        atol=1e-9)


def test_6d_output_gives_rotations():
    R = rotation_6d_to_rotmat(torch.randn(100, 6, dtype=torch.float64))
    eye = torch.eye(3, dtype=torch.float64)
    assert torch.allclose(R.transpose(-1, -2) @ R, eye.expand_as(R), atol=1e-12)
    assert torch.allclose(torch.linalg.det(R), torch.ones(100, dtype=torch.float64))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_geodesic_gradient_is_finite_at_exactly_pi(dtype):
    """A prediction half a turn from the truth (training meets them) must not give NaN."""
    for axis in np.eye(3):
        r = torch.tensor(axis * np.pi, dtype=dtype, requires_grad=True)
        d = geodesic_distance(rotvec_to_rotmat(r), torch.eye(3, dtype=dtype))
        d.backward()
        assert d.item() == pytest.approx(np.pi, abs=1e-3)
        assert torch.isfinite(r.grad).all()
