"""Score methods on a test set: each checkpoint's rotation (with the case's translation
estimate), and baseline poses that come with the cases (PoseCNN, with and without ICP).

A record per (method, case): frame_id, group, O, rotation error (deg), symmetry-aware error,
ADD, ADD-S (m), translation error (m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eval.metrics import add, adds, rotation_error_deg
from eval.sources import TestSet
from learn.checkpoint import SAME_POINTS_M, CheckpointError
from learn.predict import Predictor


def check_compatible(predictor: Predictor, test: TestSet) -> None:
    """Refuse a checkpoint whose object frame differs from the test data's."""
    mine, theirs = predictor.identity, test.identity
    if mine.name != theirs.name:
        raise CheckpointError(f"--checkpoint {predictor.path}: trained for {mine.name}, but "
                              f"the test object is {theirs.name}")
    if not mine.same_frame(theirs):
        raise CheckpointError(
            f"--checkpoint {predictor.path}: its object frame ({mine.asset_source}) differs "
            f"from the test data's ({theirs.asset_source}): model points differ by more than "
            f"{SAME_POINTS_M * 1000:g} mm (hash {mine.points_hash[:12]} != "
            f"{theirs.points_hash[:12]})")


def method_name(path: str | Path, taken: set[str]) -> str:
    """A short label for a checkpoint: its run folder (and file when not best.pt)."""
    p = Path(path)
    name = p.parent.name if p.name in ("best.pt", "last.pt") else p.stem
    if p.name == "last.pt":
        name += " (last)"
    while name in taken:
        name += "'"
    return name


def score(method: str, test: TestSet, rotations: np.ndarray, translations: np.ndarray
          ) -> list[dict]:
    symmetric = test.identity.symmetry if test.identity.symmetry["kind"] != "none" else None
    R_true = np.stack([c.pose[:3, :3] for c in test.cases])
    err = rotation_error_deg(rotations, R_true)
    sym = rotation_error_deg(rotations, R_true, symmetric) if symmetric else err
    records = []
    for i, case in enumerate(test.cases):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotations[i], translations[i]
        records.append({
            "method": method, "frame_id": case.frame_id, "group": case.group,
            "object": test.identity.name, "occlusion": case.occlusion,
            "rot_err_deg": float(err[i]), "rot_err_sym_deg": float(sym[i]),
            "add_m": add(test.model_points, T, case.pose),
            "adds_m": adds(test.model_points, T, case.pose),
            "t_err_m": float(np.linalg.norm(translations[i] - case.pose[:3, 3])),
            "R_pred": rotations[i].tolist(), "t_pred": translations[i].tolist()})
    return records


def evaluate(checkpoints: list[str | Path], test: TestSet, seed: int = 0) -> list[dict]:
    """Records of every checkpoint and every baseline on the test set."""
    if not test.cases:
        raise CheckpointError("no test cases: nothing to evaluate")
    predictors, names = [], set()
    for path in checkpoints:
        p = Predictor.load(path)
        check_compatible(p, test)
        predictors.append((method_name(path, names), p))
        names.add(predictors[-1][0])
    translations = np.stack([c.translation for c in test.cases])
    records = []
    for name, p in predictors:
        R = p.predict([c.points - c.translation for c in test.cases], seed=seed)
        records += score(name, test, R, translations)
    for baseline in sorted({b for c in test.cases for b in c.baselines}):
        cases = [c for c in test.cases if baseline in c.baselines]
        sub = TestSet(cases, test.identity, test.model_points, {}, test.image_of, "")
        poses = np.stack([c.baselines[baseline] for c in cases])
        records += score(baseline, sub, poses[:, :3, :3], poses[:, :3, 3])
    return records
