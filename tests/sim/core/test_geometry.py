"""sim.core.geometry: the rigid transform and back-projection, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.core.camera import Intrinsics
from sim.core.geometry import backproject, transform_points


def random_pose(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


@pytest.mark.parametrize("batch", [(), (7,), (4, 5)])
def test_transform_points_is_the_homogeneous_product(batch):
    T = random_pose(0)
    points = np.random.default_rng(1).normal(size=(*batch, 3))
    homogeneous = np.concatenate([points, np.ones((*batch, 1))], axis=-1)
    expected = np.einsum("ij,...j->...i", T, homogeneous)[..., :3]
    np.testing.assert_allclose(transform_points(points, T), expected, atol=1e-12)
    np.testing.assert_allclose(transform_points(points, T[:3, :3]), expected - T[:3, 3],
                               atol=1e-12)
    back = transform_points(transform_points(points, T), np.linalg.inv(T))
    np.testing.assert_allclose(back, points, atol=1e-12)


def test_backproject_inverts_the_projection():
    K = Intrinsics.ycbv()
    rng = np.random.default_rng(2)
    depth = rng.uniform(0.3, 2.0, (K.height, K.width))
    mask = rng.uniform(size=depth.shape) < 0.01
    points = backproject(depth, K.K, mask)
    assert points.dtype == np.float32 and points.shape == (mask.sum(), 3)
    v, u = np.nonzero(mask)  # row-major order
    np.testing.assert_allclose(K.project(points.astype(np.float64)), np.stack([u, v], 1),
                               atol=1e-3)
    np.testing.assert_allclose(points[:, 2], depth[v, u], rtol=1e-6)


@pytest.mark.parametrize("call, message", [
    (lambda: transform_points(np.zeros((5, 4)), np.eye(4)),
     "points: expected (..., 3), got (5, 4)"),
    (lambda: transform_points(np.zeros((5, 3)), np.eye(3, 4)), "T: expected (4, 4), got (3, 4)"),
    (lambda: backproject(np.zeros((4, 5)), np.eye(3), np.zeros((4, 4), bool)),
     "mask: expected (4, 5), got (4, 4)"),
    (lambda: backproject(np.zeros((4, 5)), np.eye(4), np.zeros((4, 5), bool)),
     "K: expected (3, 3), got (4, 4)"),
])
def test_wrong_shapes_name_the_argument(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value) == message


def test_backproject_scales_a_stored_depth_at_the_masked_pixels():
    rng = np.random.default_rng(5)
    depth = rng.integers(0, 20000, (48, 64)).astype(np.uint16)
    mask = rng.random((48, 64)) < 0.3
    K = Intrinsics.ycbv().K
    scaled = backproject(depth, K, mask, 1e-4)
    np.testing.assert_array_equal(scaled, backproject(depth.astype(np.float64) * 1e-4, K, mask))
    assert scaled.dtype == np.float32 and scaled.shape == (mask.sum(), 3)
