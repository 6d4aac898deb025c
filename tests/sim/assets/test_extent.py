"""Asset extents (sim/assets/extent.py): radius, stable poses and footprints of a box, by
hand."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.assets.extent import (
    base_pose,
    down_directions,
    footprint_radius,
    footprint_within,
    hull_vertices,
    radius,
    resting_poses,
)
from tests.helpers import box_asset


def test_radius_and_hull_of_a_box():
    box = box_asset((0.1, 0.2, 0.4), name="extent_box")
    assert radius(box) == pytest.approx(np.sqrt(0.1**2 + 0.2**2 + 0.4**2) / 2)
    assert len(hull_vertices(box)) == 8


def test_stable_poses_rest_on_z0_centred():
    box = box_asset((0.1, 0.2, 0.4), name="extent_box_rest")
    poses, probs = resting_poses(box)
    assert probs.sum() == pytest.approx(1.0) and len(poses) >= 3
    heights = set()
    for T in poses:
        hull = hull_vertices(box) @ T[:3, :3].T + T[:3, 3]
        assert hull[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # on the plane
        centre = (hull[:, :2].min(0) + hull[:, :2].max(0)) / 2
        np.testing.assert_allclose(centre, 0.0, atol=1e-9)  # footprint centred
        heights.add(round(float(hull[:, 2].max()), 6))
    assert heights <= {0.1, 0.2, 0.4} and 0.1 in heights  # lying flat is one of them


def test_footprint_radius_and_within():
    box = box_asset((0.2, 0.1, 0.05))
    upright = np.eye(4)
    assert footprint_radius(box, upright) == pytest.approx(np.hypot(0.1, 0.05))
    yaw = np.eye(4)
    yaw[:3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    assert footprint_radius(box, yaw) == pytest.approx(np.hypot(0.1, 0.05))
    assert footprint_within(box, upright, np.array([0.1001, 0.0501]))
    assert not footprint_within(box, upright, np.array([0.09, 0.05]))
    assert footprint_within(box, yaw, np.array([0.0501, 0.1001]))
    shifted = upright.copy()
    shifted[0, 3] = 0.02
    assert not footprint_within(box, shifted, np.array([0.11, 0.06]))


def test_the_base_is_the_stable_pose_nearest_the_frames_minus_z():
    """A tall box stands on -z though lying is likelier; every pose is kept at threshold 0."""
    box = box_asset((0.05, 0.08, 0.2), name="extent_box_base")
    poses, probs = resting_poses(box, threshold=0.0)
    assert len(poses) == 6 and probs.sum() == pytest.approx(1.0)
    downs = down_directions(poses)
    np.testing.assert_allclose(np.linalg.norm(downs, axis=1), 1.0)
    base = base_pose(box)
    np.testing.assert_allclose(down_directions(base[None])[0], [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(base[:3, :3] @ [0, 0, -1], [0, 0, -1], atol=1e-9)
    k = int(np.argmax(-downs[:, 2]))
    assert probs[k] < probs.max()  # the quasi-static estimate prefers a side
