"""Pose search: a built-in object rendered at a known pose is found again, uniquely for an
asymmetric object; angles modulo symmetry; the render cost."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.assets import builtin_asset
from sim.core.camera import Intrinsics
from sim.label.fit import TRUNCATION, ModelDepth, fit_pose, render_cost, symmetric_angle
from sim.label.frames import RealFrame

CAMERA = Intrinsics(400.0, 400.0, 160.0, 120.0, 320, 240)


def pose(rotvec, t) -> np.ndarray:
    P = np.eye(4)
    P[:3, :3], P[:3, 3] = Rotation.from_rotvec(rotvec).as_matrix(), t
    return P


def rotation_deg(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude()))


def test_a_rendered_drill_is_found_again():
    drill = builtin_asset("035_power_drill")
    truth = pose([0.4, -1.1, 0.7], [0.02, -0.01, 0.8])
    depth_of = ModelDepth(CAMERA, drill)
    try:
        model = depth_of(truth)
        wall = np.where(model > 0, model, 1.2).astype(np.float32)  # a wall behind it
        frame = RealFrame("000001", np.zeros((240, 320, 3), np.uint8), wall, CAMERA)
        fit = fit_pose(frame, model > 0, drill, depth_of, starts=40)
    finally:
        depth_of.close()
    assert rotation_deg(fit.pose, truth) < 2.0
    assert np.linalg.norm(fit.pose[:3, 3] - truth[:3, 3]) < 0.003
    assert fit.cost < 0.002 and fit.unambiguous and fit.ambiguity_ratio > 3


def test_symmetric_angle_forgets_turns_about_the_axis():
    can = builtin_asset("005_tomato_soup_can")  # continuous about z, with the end flip
    R = Rotation.from_rotvec([0.3, 0.2, 0.1]).as_matrix()
    turn = Rotation.from_rotvec([0.0, 0.0, 2.0]).as_matrix()
    flip = Rotation.from_rotvec([np.pi, 0.0, 0.0]).as_matrix()
    tilt = Rotation.from_rotvec([0.5, 0.0, 0.0]).as_matrix()
    assert symmetric_angle(R, R @ turn, can) == pytest.approx(0.0, abs=1e-4)
    assert symmetric_angle(R, R @ flip, can) == pytest.approx(0.0, abs=1e-4)
    assert symmetric_angle(R, R @ tilt, can) == pytest.approx(np.degrees(0.5), abs=1e-4)
    drill = builtin_asset("035_power_drill")  # no symmetry: the plain geodesic angle
    assert symmetric_angle(R, R @ turn, drill) == pytest.approx(np.degrees(2.0), abs=1e-4)


def test_render_cost_is_a_truncated_mean_over_silhouette_and_segment():
    real = np.full((2, 4), 1.0, np.float32)
    rendered = np.array([[1.0, 1.004, 0.0, 0.0], [1.1, 0.0, 0.0, 0.0]], np.float32)
    segment = np.array([[True, True, True, False], [False, False, False, False]])
    # pixels: exact (0), 4 mm (0.004), segment off the model (TRUNCATION), 10 cm (truncated)
    expected = (0.0 + 0.004 + TRUNCATION + TRUNCATION) / 4
    assert render_cost(real, rendered, segment) == pytest.approx(expected, rel=1e-5)
