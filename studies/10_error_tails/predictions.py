"""One model's rotations on a sim-generate test set, case by case as eval-run scores them, for
the studies that read the predicted rotations themselves rather than their errors
(studies/10_error_tails/half_turn.py, studies/10_error_tails/axis_twist.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.evaluate import evaluate
from eval.registration import in_registered_frame, read_registration
from eval.testsets import shard_test_set


@dataclass(frozen=True)
class Predictions:
    """The B cases a model made a pose for: its rotations R_pred (B, 3, 3) and the labels
    R_true (B, 3, 3), both object -> camera, and each case's occlusion O (B,); and the O (M,)
    of the M cases it made none for (a segment without points: eval-run's misses)."""

    R_pred: np.ndarray
    R_true: np.ndarray
    occlusion: np.ndarray
    missed_occlusion: np.ndarray


def predict_test_set(checkpoint: str | Path, data: str | Path, object_name: str,
                     registration: str | Path | None = None, seed: int = 0) -> Predictions:
    """The rotations of ``checkpoint`` on the test set of ``object_name`` in ``data``, with
    eval-run's model check, point sampling (``seed``, eval-run's 0 by default) and case
    order; ``registration`` (a registration.json of ``sim-assets register``) scores a
    built-in's model on scenes of a registered scan, as eval-run's ``--registration``. Raises
    CheckpointError, DataError, AssetError, ShardError or OSError with a one-line message."""
    test = shard_test_set(data, object_name)
    reg = read_registration(registration) if registration else None
    if reg is not None:
        test = in_registered_frame(test, reg, "gt")
    scores = evaluate([checkpoint], test, seed=seed, registration=reg)[:len(test.cases)]
    made = [(s, c) for s, c in zip(scores, test.cases) if s.output]
    return Predictions(
        np.array([s.R_pred for s, _ in made], dtype=float).reshape(-1, 3, 3),
        np.array([c.pose[:3, :3] for _, c in made], dtype=float).reshape(-1, 3, 3),
        np.array([c.occlusion for _, c in made], dtype=float),
        np.array([c.occlusion for s, c in zip(scores, test.cases) if not s.output], dtype=float))
