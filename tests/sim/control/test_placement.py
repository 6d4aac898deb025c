"""Occluder lines (sim/control/placement.py): resting occluders stand on the support between
target and camera; floating ones stay clear of both and cross the line of sight."""

import numpy as np
import pytest

from sim.assets.extent import hull_vertices, radius
from sim.control.placement import floating_line, resting_line
from sim.core.camera import look_at
from sim.core.geometry import transform_points
from tests.helpers import box_asset, translation

TARGET = box_asset((0.1, 0.1, 0.2), name="placement_target")
OCCLUDER = box_asset((0.12, 0.08, 0.1), name="placement_occluder", class_id=31)


def camera(eye) -> np.ndarray:
    return look_at(np.asarray(eye, float), np.array([0.0, 0.0, 0.1]))


def test_resting_line_stands_on_the_support_towards_the_camera():
    target_pose = translation(0, 0, 0.1)
    T = camera([0.8, 0.0, 0.4])
    rng = np.random.default_rng(0)
    for _ in range(10):
        line = resting_line(OCCLUDER, TARGET, target_pose, T, rng)
        assert line.placement == "resting" and line.frame is None
        for s in (-line.reach, 0.0, line.reach):
            hull = transform_points(hull_vertices(OCCLUDER), line.pose(s))
            assert hull[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # on the support z = 0
        centre = line.pose(0.0)[:3, 3]
        assert centre[0] > 0  # on the camera's side of the target
        assert abs(centre[1]) < 1e-9  # on the line from the target towards the camera
        np.testing.assert_allclose(line.pose(0.05)[:2, 3] - centre[:2], [0, 0.05], atol=1e-9)


def test_resting_line_is_none_straight_above_the_target():
    T = look_at(np.array([0.0, 0.0, 1.0]), np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    assert resting_line(OCCLUDER, TARGET, translation(0, 0, 0.1), T,
                        np.random.default_rng(0)) is None


def test_floating_line_keeps_clear_of_target_and_camera():
    target_pose = translation(0, 0, 0.1)
    T = camera([0.8, 0.0, 0.4])
    distance = np.linalg.norm(T[:3, 3] - target_pose[:3, 3])
    line = floating_line(OCCLUDER, TARGET, target_pose, T, np.random.default_rng(1))
    assert line.placement == "floating"
    centre = line.pose(0.0)[:3, 3]
    to_target = np.linalg.norm(centre - target_pose[:3, 3])
    to_camera = np.linalg.norm(centre - T[:3, 3])
    assert to_target >= radius(TARGET) + radius(OCCLUDER) + 0.02 - 1e-9
    assert to_camera >= 0.15 - 1e-9
    assert to_target + to_camera == pytest.approx(distance)  # on the line of sight at s = 0
    R = line.pose(0.0)[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
