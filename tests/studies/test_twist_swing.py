"""studies/10_error_tails/twist_swing.py: the twist-swing split, against turns worked out by
hand, over shapes and dtypes, and the geodesic's triangle inequality."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.metrics import rotation_error_deg
from tests.helpers import study_module

twist_swing_deg = study_module("twist_swing").twist_swing_deg

Z = np.array([0.0, 0.0, 1.0])


def turn(axes: str, degrees: list[float]) -> np.ndarray:
    """(3, 3): intrinsic turns, the first applied last (E = R_axes[0] @ R_axes[1] ...)."""
    return Rotation.from_euler(axes.upper(), degrees, degrees=True).as_matrix()


@pytest.mark.parametrize("E, twist, swing", [
    (turn("z", [150]), 150.0, 0.0),  # about the axis: all twist
    (turn("x", [40]), 0.0, 40.0),  # about a perpendicular axis: all swing
    (turn("x", [170]), 0.0, 170.0),  # nearly upside down (at 180 the twist is arbitrary)
    (turn("xz", [40, 30]), 30.0, 40.0),  # E = S T: twist 30 first, then swing 40
    (turn("yz", [-70, 120]), 120.0, 70.0),
])
def test_a_turn_splits_into_its_twist_and_swing(E, twist, swing):
    R_true = Rotation.random(random_state=3).as_matrix()
    t, s = twist_swing_deg((R_true @ E)[None], R_true[None], Z)  # E in the object frame
    assert t[0] == pytest.approx(twist, abs=1e-6) and s[0] == pytest.approx(swing, abs=1e-6)
    # the same turns about another axis: conjugated by R0, about R0 z
    R0 = Rotation.random(random_state=5).as_matrix()
    t, s = twist_swing_deg((R_true @ R0 @ E @ R0.T)[None], R_true[None], R0 @ Z)
    assert t[0] == pytest.approx(twist, abs=1e-6) and s[0] == pytest.approx(swing, abs=1e-6)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("batch", [1, 7])
def test_twist_and_swing_bound_the_error_over_shapes_and_dtypes(dtype, batch):
    R_true = Rotation.random(batch, random_state=1).as_matrix().astype(dtype)
    R_pred = Rotation.random(batch, random_state=2).as_matrix().astype(dtype)
    axis = np.array([1.0, 2.0, -2.0])  # not unit: normalised
    twist, swing = twist_swing_deg(R_pred, R_true, axis)
    error = rotation_error_deg(R_pred, R_true)
    assert twist.shape == swing.shape == (batch,)
    tol = 1e-3 if dtype == np.float32 else 1e-7
    assert np.all((0 <= twist) & (twist <= 180 + tol) & (0 <= swing) & (swing <= 180 + tol))
    # each part is at most the whole, and the whole at most the sum (E = S T, geodesic)
    assert np.all(np.maximum(twist, swing) <= error + tol)
    assert np.all(error <= twist + swing + tol)
    # exactly: S's axis is perpendicular to T's, so cos(e/2) = cos(t/2) cos(s/2)
    half = np.radians([error, twist, swing]) / 2
    np.testing.assert_allclose(np.cos(half[0]), np.cos(half[1]) * np.cos(half[2]), atol=tol)
    # the same error with the axis scaled: only its direction counts
    again = twist_swing_deg(R_pred, R_true, axis / 3)
    np.testing.assert_allclose(again, (twist, swing), atol=tol)


def test_bad_shapes_and_a_zero_axis_are_refused_by_name():
    with pytest.raises(ValueError, match=r"R_pred: expected \(\*, 3, 3\), got \(3, 3\)"):
        twist_swing_deg(np.eye(3), np.eye(3)[None], Z)
    with pytest.raises(ValueError, match=r"axis: expected \(3,\)"):
        twist_swing_deg(np.eye(3)[None], np.eye(3)[None], Z[:2])
    with pytest.raises(ValueError, match=r"R_true: expected \(2, 3, 3\)"):
        twist_swing_deg(np.stack([np.eye(3)] * 2), np.eye(3)[None], Z)
    with pytest.raises(ValueError, match=r"axis: expected a non-zero"):
        twist_swing_deg(np.eye(3)[None], np.eye(3)[None], np.zeros(3))
