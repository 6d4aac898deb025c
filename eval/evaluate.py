"""Score methods on a test set: each checkpoint's and each ``--model``'s rotation (with the
case's translation estimate; both through eval/method.py's interface), the poses of BOP
results files, and baseline poses that come with the cases (PoseCNN, with and without ICP).

A ``Score`` (eval/results.py) per (method, case), for every method on every case: frame_id,
group, O, occluder, whether the method produced a pose (``output``), rotation error (deg),
symmetry-aware error, ADD, ADD-S (m), translation error (m). A method that produced no pose
for a case (a checkpoint without segment points or translation estimate, PoseCNN without a
detection) scores it as a miss: every error is ``inf``, as in the YCB-Video toolbox.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.bop_results import BOPEstimate, method_of, read_bop_results
from eval.bop_scores import DepthRenders, ImageKey, assign, by_image, correct, estimates_of
from eval.bop_summary import BOPSummary, summarise
from eval.method import ModelError, RotationModel, checkpoint_model, make_model, predict_all
from eval.metrics import add, adds, rotation_error_deg
from eval.results import Score
from eval.testsets import TestSet
from learn.checkpoint import CheckpointError
from learn.data import DataError
from learn.precision import Precision
from learn.predict import Predictor


def check_compatible(predictor: Predictor, test: TestSet,
                     registration: dict | None = None) -> None:
    """Refuse a checkpoint whose object frame differs from the test data's, unless
    ``registration`` (a registration.json of ``sim-assets register``) registers the test
    object's model to the checkpoint's: each identity's points hash is the built-in's or the
    registered copy's (the test data moved into the built-in's frame by
    ``in_registered_frame``)."""
    mine, theirs = predictor.identity, test.identity
    if mine.name != theirs.name:
        raise CheckpointError(f"--checkpoint {predictor.path}: trained for {mine.name}, but "
                              f"the test object is {theirs.name}")
    if registration is not None:
        # either side the built-in or the registered copy (both in the built-in's frame): a
        # model of one scored on scenes of the other, or a model of the copy on its own scenes
        models = (registration.get("builtin_points_hash"),
                  registration.get("registered_points_hash"))
        if mine.points_hash not in models or theirs.points_hash not in models:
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


@dataclass(frozen=True)
class MethodRun:
    """One method's output on a test set: a (4, 4) pose per case (None: a miss), the seconds
    its predictions took (None: not measured), and, for a results file, its estimates by
    image as given (eval/bop_scores.py)."""

    name: str
    poses: list[np.ndarray | None]
    seconds: float | None = None
    estimates: dict[ImageKey, list[BOPEstimate]] | None = None


@dataclass(frozen=True)
class Evaluation:
    """Every method that ran, their scores, and the one-line error of each method that
    failed (a user's model: eval/method.py), which has no scores."""

    runs: list[MethodRun]
    scores: list[Score]
    failures: list[str]


def model_run(name: str, model: RotationModel, test: TestSet) -> MethodRun:
    """A RotationModel's poses: its rotation of each case with a segment and a translation
    estimate, at that translation; ModelError naming the case when it fails."""
    runnable = [i for i, c in enumerate(test.cases) if c.has_input]
    R, seconds = predict_all(name, model, [test.cases[i].points - test.cases[i].translation
                                           for i in runnable],
                             [test.cases[i].frame_id for i in runnable])
    poses: list[np.ndarray | None] = [None] * len(test.cases)
    for i, R_i in zip(runnable, R):
        poses[i] = pose(R_i, test.cases[i].translation)
    return MethodRun(name, poses, seconds)


def results_run(path: str | Path, test: TestSet, taken: set[str]) -> MethodRun:
    """A BOP results CSV as a method named after the file (eval/bop_results.py): its
    estimates of the test object in the test set's images; each case's pose for the rotation
    tables by ``assign``."""
    if test.bop_object is None or any(c.group for c in test.cases):
        raise DataError(f"--results {path}: needs BOP image ids (a BOP dataset, or our data "
                        "through its BOP export or one dataset; not a sweep or benchmark)")
    images = set(by_image(test))
    estimates: dict[ImageKey, list[BOPEstimate]] = {}
    for e in read_bop_results(path):
        key = ("", e.scene_id, e.im_id)
        if e.obj_id == test.bop_object.obj_id and key in images:
            estimates.setdefault(key, []).append(e)
    name = method_of(path)
    while name in taken:
        name += "'"
    return MethodRun(name, assign(test, estimates), None, estimates)


def run_methods(checkpoints: list[str | Path], test: TestSet, seed: int = 0,
                registration: dict | None = None, precision: Precision = "fp32",
                models: list[str] = (), results: list[str | Path] = ()) -> Evaluation:
    """Every checkpoint (its products in ``precision``, its point sampling seeded by
    ``seed``), every ``--model`` factory (eval/method.py), every results CSV and every
    baseline of the cases, scored on every case (``registration``: see
    ``check_compatible``). Checkpoints and results files that cannot be read raise; a model
    that fails is left out and its error kept in ``failures``."""
    if not test.cases:
        raise CheckpointError("no test cases: nothing to evaluate")
    predictors, names = [], set()
    for path in checkpoints:
        p = Predictor.load(path, precision)
        check_compatible(p, test, registration)
        predictors.append((method_name(path, names), p))
        names.add(predictors[-1][0])
    runs, failures = [], []
    for name, p in predictors:
        runs.append(model_run(name, checkpoint_model(p, seed), test))
    for spec in models:
        name = Path(spec.rpartition(":")[0].removesuffix(".py")).name.rpartition(".")[2]
        while name in names:
            name += "'"
        names.add(name)
        try:
            runs.append(model_run(name, make_model(spec, test.identity.name,
                                                   test.model_points), test))
        except ModelError as exc:
            failures.append(str(exc))
    for path in results:
        runs.append(results_run(path, test, names))
        names.add(runs[-1].name)
    for baseline in sorted({b for c in test.cases for b in c.baselines}):
        runs.append(MethodRun(baseline, [c.baselines.get(baseline) for c in test.cases]))
    return Evaluation(runs, [s for r in runs for s in score(r.name, test, r.poses)], failures)


def bop_summaries(test: TestSet, runs: list[MethodRun]) -> dict[str, BOPSummary]:
    """Every method's BOP scores (VSD rendered with our renderer), by name."""
    renders = DepthRenders(test.bop_object) if test.bop_object is not None else None
    occlusion = np.array([c.occlusion for c in test.cases])
    try:
        return {r.name: summarise(correct(test, estimates(test, r), renders), occlusion)
                for r in runs}
    finally:
        if renders is not None:
            renders.close()


def estimates(test: TestSet, run: MethodRun) -> dict[ImageKey, list[BOPEstimate]]:
    """A method's estimates by image: a results file's as given, else one per case with a
    pose."""
    return run.estimates if run.estimates is not None else estimates_of(test, run.poses,
                                                                         run.seconds)


def evaluate(checkpoints: list[str | Path], test: TestSet, seed: int = 0,
             registration: dict | None = None, precision: Precision = "fp32") -> list[Score]:
    """Scores of every checkpoint (its products in ``precision``) and every baseline on every
    case of the test set (``registration``: see ``check_compatible``)."""
    return run_methods(checkpoints, test, seed, registration, precision).scores
