"""studies/10_error_tails/predictions.py: a model's rotations on a test set are those eval-run
scores, its misses are counted, and another seed draws other points."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from eval.evaluate import evaluate
from eval.metrics import rotation_error_deg
from eval.testsets import shard_test_set
from learn.data import DataError
from tests.helpers import study_module

predictions = study_module("predictions")


def test_the_rotations_give_eval_runs_errors_case_by_case(tiny_runs, drill80):
    made = predictions.predict_test_set(tiny_runs["dg"], drill80, "drill")
    scores = [s for s in evaluate([tiny_runs["dg"]], shard_test_set(drill80, "drill"))
              if s.output]
    n = len(scores)
    assert n > 0 and made.R_pred.shape == made.R_true.shape == (n, 3, 3)
    np.testing.assert_allclose(rotation_error_deg(made.R_pred, made.R_true),
                               [s.rot_err_deg for s in scores], atol=1e-6)
    np.testing.assert_allclose(made.occlusion, [s.occlusion for s in scores])
    assert made.missed_occlusion.shape == (0,)
    other = predictions.predict_test_set(tiny_runs["dg"], drill80, "drill", seed=1)
    np.testing.assert_array_equal(other.R_true, made.R_true)  # the same cases, other points
    assert not np.allclose(other.R_pred, made.R_pred)


def test_a_case_without_points_is_a_miss_with_its_occlusion(tiny_runs, drill80, monkeypatch):
    test = shard_test_set(drill80, "drill")
    emptied = replace(test.cases[2], points=np.zeros((0, 3)))
    test = replace(test, cases=[*test.cases[:2], emptied, *test.cases[3:]])
    monkeypatch.setattr(predictions, "shard_test_set", lambda *_: test)
    made = predictions.predict_test_set(tiny_runs["pn"], drill80, "drill")
    assert len(made.R_pred) == len(test.cases) - 1
    np.testing.assert_array_equal(made.missed_occlusion, [emptied.occlusion])
    kept = [c.pose[:3, :3] for i, c in enumerate(test.cases) if i != 2]
    np.testing.assert_allclose(made.R_true, kept)


def test_an_object_the_data_does_not_hold_is_a_data_error(tiny_runs, drill80):
    with pytest.raises(DataError):
        predictions.predict_test_set(tiny_runs["pn"], drill80, "banana")
