"""eval/predictions.py: a model's rotations on a test set are those eval-run scores."""

from __future__ import annotations

import numpy as np
import pytest

from eval.evaluate import evaluate
from eval.metrics import rotation_error_deg
from eval.predictions import predict_test_set
from eval.sources import shard_test_set
from learn.data import DataError


def test_the_rotations_give_eval_runs_errors_case_by_case(tiny_runs, drill80):
    made = predict_test_set(tiny_runs["dg"], drill80, "drill")
    test = shard_test_set(drill80, "drill")
    scores = [s for s in evaluate([tiny_runs["dg"]], test) if s.output]
    n = len(scores)
    assert n > 0 and made.R_pred.shape == made.R_true.shape == (n, 3, 3)
    np.testing.assert_allclose(rotation_error_deg(made.R_pred, made.R_true),
                               [s.rot_err_deg for s in scores], atol=1e-6)
    np.testing.assert_allclose(made.occlusion, [s.occlusion for s in scores])
    np.testing.assert_allclose(made.R_pred @ np.swapaxes(made.R_pred, 1, 2),
                               np.broadcast_to(np.eye(3), (n, 3, 3)), atol=1e-5)


def test_an_object_the_data_does_not_hold_is_a_data_error(tiny_runs, drill80):
    with pytest.raises(DataError):
        predict_test_set(tiny_runs["pn"], drill80, "banana")
