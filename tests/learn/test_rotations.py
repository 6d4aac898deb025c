"""learn.rotations against scipy, gradchecks at the hard angles, symmetry-aware distance."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from learn.rotations import (
    geodesic_distance,
    hat,
    quat_to_rotvec,
    rotation_6d_to_rotmat,
    rotmat_to_quat,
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
def test_geodesic_distance_of_a_rotation_to_itself_is_exactly_zero(dtype):
    R = rotvec_to_rotmat(torch.from_numpy(random_rotvecs(50, seed=3)).to(dtype))
    assert torch.equal(geodesic_distance(R, R), torch.zeros(50, dtype=dtype))
    r = torch.zeros(3, dtype=dtype, requires_grad=True)
    geodesic_distance(rotvec_to_rotmat(r), torch.eye(3, dtype=dtype)).backward()
    assert torch.equal(r.grad, torch.zeros(3, dtype=dtype))
    # just above 0 the value is the angle, not a clamp's (1e-9 rad before)
    small = rotvec_to_rotmat(torch.tensor([1e-6, 0, 0], dtype=torch.float64))
    assert geodesic_distance(small, torch.eye(3, dtype=torch.float64)).item() == \
        pytest.approx(1e-6, rel=1e-6)


@pytest.mark.parametrize("x, what", [
    (torch.zeros(6), "first 3-vector of norm 0"),
    (torch.tensor([1e-9, 0, 0, 0, 1, 0]), "first 3-vector of norm 1e-09"),
    (torch.tensor([1.0, 0, 0, 2, 0, 0]), "second 3-vector, orthogonal to the first, of norm 0"),
])
def test_6d_without_a_rotation_raises(x, what):
    with pytest.raises(ValueError, match=what):
        rotation_6d_to_rotmat(x.double())
    assert rotation_6d_to_rotmat(torch.tensor([1e-7, 0, 0, 0, 1e-7, 0])).shape == (3, 3)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_geodesic_gradient_is_finite_at_exactly_pi(dtype):
    """A prediction half a turn from the truth (training meets them) must not give NaN."""
    for axis in np.eye(3):
        r = torch.tensor(axis * np.pi, dtype=dtype, requires_grad=True)
        d = geodesic_distance(rotvec_to_rotmat(r), torch.eye(3, dtype=dtype))
        d.backward()
        assert d.item() == pytest.approx(np.pi, abs=1e-3)
        assert torch.isfinite(r.grad).all()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("batch", [(), (10,), (23, 5)])
def test_batch_shapes_and_dtypes(batch, dtype):
    """Every function keeps the batch axes and the dtype, and each element agrees with scipy
    on the flattened batch."""
    n = int(np.prod(batch, dtype=int))
    r_np = random_rotvecs(max(n, 1), seed=3)[:n].reshape(*batch, 3)
    r = torch.from_numpy(r_np).to(dtype)
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    R = rotvec_to_rotmat(r)
    assert R.shape == (*batch, 3, 3) and R.dtype == dtype
    expected = Rotation.from_rotvec(r.double().numpy().reshape(-1, 3)).as_matrix()
    np.testing.assert_allclose(R.double().numpy().reshape(-1, 3, 3), expected, atol=tol)
    q = rotmat_to_quat(R)
    assert q.shape == (*batch, 4) and q.dtype == dtype
    scipy_q = Rotation.from_matrix(expected).as_quat()[:, [3, 0, 1, 2]]  # (x,y,z,w) -> wxyz
    scipy_q *= np.sign(scipy_q[:, :1])
    np.testing.assert_allclose(q.double().numpy().reshape(-1, 4), scipy_q, atol=10 * tol)
    back = quat_to_rotvec(q)
    assert back.shape == (*batch, 3) and rotmat_to_rotvec(R).shape == (*batch, 3)
    np.testing.assert_allclose(back.double().numpy(), r_np, atol=1e-3 if tol > 1e-6 else 1e-9)
    d = geodesic_distance(R, R.transpose(-1, -2))  # angle of R R = twice the angle, wrapped
    assert d.shape == batch and d.dtype == dtype
    angle = np.linalg.norm(r_np, axis=-1)
    np.testing.assert_allclose(d.double().numpy(), np.minimum(2 * angle, 2 * np.pi - 2 * angle),
                               atol=1e-3 if tol > 1e-6 else 1e-6)
    eye = torch.eye(3, dtype=dtype)[None]
    assert symmetric_geodesic_distance(R, R, eye).shape == batch
    assert hat(r).shape == (*batch, 3, 3)
    x6 = torch.tensor([1.0, 1, 1, 1, 2, 3], dtype=dtype).expand(*batch, 6)  # not parallel
    assert rotation_6d_to_rotmat(x6).shape == (*batch, 3, 3)


@pytest.mark.parametrize("call, message", [
    (lambda: rotvec_to_rotmat(torch.zeros(5, 4)), "rotvec: expected (..., 3), got (5, 4)"),
    (lambda: rotvec_to_rotmat(torch.zeros(())), "rotvec: expected (..., 3), got ()"),
    (lambda: hat(torch.zeros(2, 2)), "v: expected (..., 3), got (2, 2)"),
    (lambda: rotmat_to_quat(torch.zeros(5, 3)), "R: expected (..., 3, 3), got (5, 3)"),
    (lambda: rotmat_to_rotvec(torch.zeros(4, 3, 4)), "R: expected (..., 3, 3), got (4, 3, 4)"),
    (lambda: quat_to_rotvec(torch.zeros(7, 3)), "q: expected (..., 4), got (7, 3)"),
    (lambda: geodesic_distance(torch.zeros(2, 3, 3), torch.zeros(2, 9)),
     "R2: expected (..., 3, 3), got (2, 9)"),
    (lambda: symmetric_geodesic_distance(torch.zeros(3, 3), torch.zeros(3, 3),
                                         torch.zeros(3, 3)),
     "discrete: expected (*, 3, 3), got (3, 3)"),
    (lambda: symmetric_geodesic_distance(torch.zeros(3, 3), torch.zeros(3, 3),
                                         torch.zeros(1, 3, 3), torch.zeros(1, 3)),
     "axis: expected (3,), got (1, 3)"),
    (lambda: rotation_6d_to_rotmat(torch.zeros(8, 9)), "x: expected (..., 6), got (8, 9)"),
])
def test_wrong_shapes_name_the_argument(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value) == message
