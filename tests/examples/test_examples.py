"""The example models of examples/: the principal-axes baseline finds a rotation from a
whole-object segment, random rotations are rotations, and eval-run scores the baseline."""

from __future__ import annotations

import json

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from eval.cli import main as eval_main
from examples import principal_axes, random_rotations
from learn.rotations import geodesic_distance
from sim.assets import builtin_asset


def test_the_principal_axes_of_a_whole_object_give_its_rotation():
    """The drill's model points seen whole: the right one of the four sign choices is the
    one whose fit is best."""
    model = builtin_asset("035_power_drill").model_points.astype(np.float32)
    predict = principal_axes.factory("035_power_drill", model)
    R = Rotation.random(5, random_state=2).as_matrix()
    found = predict([model @ r.T for r in R])
    error = np.degrees(geodesic_distance(torch.as_tensor(found), torch.as_tensor(R)).numpy())
    assert found.shape == (5, 3, 3) and np.all(error < 1.0)


def test_principal_axes_are_right_handed():
    axes = principal_axes.principal_axes(np.random.default_rng(0).normal(size=(50, 3)) * [3, 2, 1])
    assert np.allclose(axes.T @ axes, np.eye(3)) and np.linalg.det(axes) > 0


def test_random_rotations_are_rotations():
    R = random_rotations.factory("x", np.zeros((1, 3)))([np.zeros((4, 3))] * 3)
    assert R.shape == (3, 3, 3) and np.allclose(R @ R.transpose(0, 2, 1), np.eye(3))


def test_eval_run_scores_the_example_baseline(reference, tmp_path):
    out = tmp_path / "r"
    assert eval_main(["--model", "examples.principal_axes:factory", "--data", str(reference),
                      "--object", "drill", "--out", str(out)]) == 0
    methods = json.loads((out / "metrics.json").read_text())["methods"]
    assert list(methods) == ["principal_axes"]
    assert methods["principal_axes"]["rot_err_deg"]["all"]["n"] > 0
