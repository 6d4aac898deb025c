"""Score methods on a test set: each checkpoint's rotation (with the case's translation
estimate), and baseline poses that come with the cases (PoseCNN, with and without ICP).

A ``Score`` (eval/results.py) per (method, case), for every method on every case: frame_id,
group, O, occluder, whether the method produced a pose (``output``), rotation error (deg),
symmetry-aware error, ADD, ADD-S (m), translation error (m). A method that produced no pose
for a case (a checkpoint without segment points or translation estimate, PoseCNN without a
detection) scores it as a miss: every error is ``inf``, as in the YCB-Video toolbox.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eval.metrics import add, adds, rotation_error_deg
from eval.results import Score
from eval.testsets import TestSet
from learn.checkpoint import CheckpointError
from learn.precision import Precision
from learn.predict import Predictor


def check_compatible(predictor: Predictor, test: TestSet,
                     registration: dict | None = None) -> None:
    """Refuse a checkpoint whose object frame differs from the test data's, unless
    ``registration`` (a registration.json of ``sim-assets register``) registers the test
    object's model to the checkpoint's: its two points hashes are the two identities'."""
    mine, theirs = predictor.identity, test.identity
    if mine.name != theirs.name:
        raise CheckpointError(f"--checkpoint {predictor.path}: trained for {mine.name}, but "
                              f"the test object is {theirs.name}")
    if registration is not None:
        if (registration.get("builtin_points_hash"), registration.get("registered_points_hash")
                ) != (mine.points_hash, theirs.points_hash):
            raise CheckpointError(
                f"--registration: it registers other models than the checkpoint's "
                f"({predictor.path}, {mine.asset_source}) and the test data's "
                f"({theirs.asset_source}) (their points hashes differ from its)")
        return
    mismatch = mine.frame_mismatch(theirs)
    if mismatch is not None:
        raise CheckpointError(
            f"--checkpoint {predictor.path}: its object frame ({mine.asset_source}) differs "
            f"from the test data's ({theirs.asset_source}): {mismatch}")


def method_name(path: str | Path, taken: set[str]) -> str:
    """A short label for a checkpoint: its run folder (and file when not best.pt)."""
    p = Path(path)
    name = p.parent.name if p.name in ("best.pt", "last.pt") else p.stem
    if p.name == "last.pt":
        name += " (last)"
    while name in taken:
        name += "'"
    return name


def score(method: str, test: TestSet, poses: list[np.ndarray | None]) -> list[Score]:
    """Scores of one method: ``poses[i]`` is its (4, 4) pose for case i, None for a miss."""
    symmetric = test.identity.symmetry if test.identity.symmetry["kind"] != "none" else None
    produced = [i for i, T in enumerate(poses) if T is not None]
    R_pred = np.stack([poses[i][:3, :3] for i in produced]) if produced else np.zeros((0, 3, 3))
    R_true = np.stack([test.cases[i].pose[:3, :3] for i in produced]) if produced else R_pred
    err = dict(zip(produced, rotation_error_deg(R_pred, R_true)))
    sym = dict(zip(produced, rotation_error_deg(R_pred, R_true, symmetric))) if symmetric \
        else err
    scores = []
    for i, case in enumerate(test.cases):
        T = poses[i]
        where = dict(method=method, frame_id=case.frame_id, group=case.group,
                     occluder=case.occluder, object=test.identity.name,
                     occlusion=case.occlusion, output=T is not None)
        if T is None:
            scores.append(Score(**where))
            continue
        scores.append(Score(
            **where, rot_err_deg=float(err[i]), rot_err_sym_deg=float(sym[i]),
            add_m=add(test.model_points, T, case.pose),
            adds_m=adds(test.model_points, T, case.pose),
            t_err_m=float(np.linalg.norm(T[:3, 3] - case.pose[:3, 3])),
            R_pred=T[:3, :3].tolist(), t_pred=T[:3, 3].tolist()))
    return scores


def pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def evaluate(checkpoints: list[str | Path], test: TestSet, seed: int = 0,
             registration: dict | None = None, precision: Precision = "fp32") -> list[Score]:
    """Scores of every checkpoint (its products in ``precision``) and every baseline on every
    case of the test set (``registration``: see ``check_compatible``)."""
    if not test.cases:
        raise CheckpointError("no test cases: nothing to evaluate")
    predictors, names = [], set()
    for path in checkpoints:
        p = Predictor.load(path, precision)
        check_compatible(p, test, registration)
        predictors.append((method_name(path, names), p))
        names.add(predictors[-1][0])
    runnable = [i for i, c in enumerate(test.cases) if c.has_input]
    scores = []
    for name, p in predictors:
        R = p.predict([test.cases[i].points - test.cases[i].translation for i in runnable],
                      seed=seed)
        poses: list[np.ndarray | None] = [None] * len(test.cases)
        for i, R_i in zip(runnable, R):
            poses[i] = pose(R_i, test.cases[i].translation)
        scores += score(name, test, poses)
    for baseline in sorted({b for c in test.cases for b in c.baselines}):
        scores += score(baseline, test, [c.baselines.get(baseline) for c in test.cases])
    return scores
