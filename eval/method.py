"""Your own rotation regressor in eval-run, through one small interface (docs/evaluation.md,
"Scoring your own method").

A **factory** ``factory(object_name, model_points) -> predict`` gets the test object's name
(``035_power_drill``) and its (N, 3) float32 model points (metres, object frame), and returns
``predict(segments) -> rotations``: ``segments`` a list of (P_i, 3) float32 arrays, the
target's visible points in the camera frame, metres, with the translation estimate removed;
``rotations`` (len(segments), 3, 3), object to camera. ``eval-run --model pkg.module:factory``
(or ``path/to/file.py:factory``) imports it (from the current folder too); our checkpoints
are wrapped in the same interface (``checkpoint_model``) and every method is run and checked
by ``predict_all``.

A model that raises, returns the wrong shape or a value that is not finite fails with a
``ModelError`` naming the method and the case.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from learn.predict import Predictor


class ModelError(ValueError):
    """A model that cannot be loaded, or whose prediction fails: one line naming the method
    and, for a prediction, the case."""


class RotationModel(Protocol):
    """``predict``: segments (P_i, 3) float32, camera frame, metres, translation removed ->
    (len(segments), 3, 3) rotations, object to camera."""

    def __call__(self, segments: list[np.ndarray]) -> np.ndarray: ...


#: ``factory(object_name, model_points (N, 3) float32 metres) -> RotationModel``
Factory = Callable[[str, np.ndarray], RotationModel]


def load_factory(spec: str) -> Factory:
    """The factory named ``package.module:attribute`` (the current folder on the import
    path) or ``path/to/file.py:attribute``; ModelError when the name is malformed, the module
    does not import or has no such callable."""
    module_name, _, attr = spec.rpartition(":")
    if not module_name or not attr:
        raise ModelError(f"--model {spec}: expected package.module:factory or "
                         "path/to/file.py:factory")
    if str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))
    try:
        if module_name.endswith(".py"):
            path = Path(module_name)
            if not path.is_file():
                raise FileNotFoundError(f"no file {path}")
            module_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except Exception as exc:  # a user's module can raise anything on import
        raise ModelError(f"--model {spec}: cannot import {module_name} "
                         f"({exc.__class__.__name__}: {exc})") from None
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise ModelError(f"--model {spec}: {module_name} has no callable {attr}")
    return factory


def make_model(spec: str, object_name: str, model_points: np.ndarray) -> RotationModel:
    """The predict callable of the factory ``spec`` for the test object."""
    try:
        model = load_factory(spec)(object_name, np.asarray(model_points, np.float32))
    except ModelError:
        raise
    except Exception as exc:  # the user's factory
        raise ModelError(f"--model {spec}: the factory raised {exc.__class__.__name__}: "
                         f"{exc}") from None
    if not callable(model):
        raise ModelError(f"--model {spec}: the factory returned {type(model).__name__}, not "
                         "a callable predict(segments)")
    return model


def checkpoint_model(predictor: Predictor, seed: int) -> RotationModel:
    """A loaded checkpoint as a RotationModel (its point sampling seeded by ``seed``)."""
    return lambda segments: predictor.predict(segments, seed=seed)


def _checked(method: str, names: Sequence[str], out: object) -> np.ndarray:
    """``out`` as a (len(names), 3, 3) float64 array; ModelError naming the first case whose
    rotation is not finite, or the count when the shape is wrong."""
    try:
        R = np.asarray(out, float)
    except (TypeError, ValueError):
        R = np.zeros(0)
    if R.shape != (len(names), 3, 3):
        one = f"case {names[0]}" if len(names) == 1 else f"{len(names)} segments"
        raise ModelError(f"{method}: predict returned shape {R.shape} for {one}; expected "
                         f"({len(names)}, 3, 3)")
    bad = np.flatnonzero(~np.isfinite(R).all(axis=(1, 2)))
    if len(bad):
        raise ModelError(f"{method}: predict returned a rotation that is not finite for case "
                         f"{names[bad[0]]}")
    return R


def _alone(method: str, model: RotationModel, segment: np.ndarray, name: str) -> np.ndarray:
    """The model on one segment, checked; ModelError naming the case."""
    try:
        out = model([segment])
    except Exception as exc:  # the user's model
        raise ModelError(f"{method}: predict raised {exc.__class__.__name__}: {exc} on case "
                         f"{name}") from None
    return _checked(method, [name], out)


def predict_all(method: str, model: RotationModel, segments: list[np.ndarray],
                names: Sequence[str]) -> tuple[np.ndarray, float]:
    """(len(segments), 3, 3) rotations of ``model`` on float32 copies of ``segments``, in
    one call (a checkpoint seeds each segment's sampling by its position), and the seconds it
    took; ``names`` name the cases in errors. When the call raises or returns the wrong shape,
    the segments are given again one at a time to find the case."""
    if not segments:
        return np.zeros((0, 3, 3)), 0.0
    batch = [np.asarray(s, np.float32) for s in segments]
    start = time.perf_counter()
    try:
        out = model(batch)
        seconds = time.perf_counter() - start
        shape_ok = np.shape(out) == (len(batch), 3, 3)
    except Exception as exc:  # the user's model, or an output numpy cannot shape
        first, shape_ok = exc, False
    else:
        first = None
    if shape_ok:
        return _checked(method, names, out), seconds
    for segment, name in zip(batch, names):
        _alone(method, model, segment, name)
    if first is not None:
        raise ModelError(f"{method}: predict raised {first.__class__.__name__}: {first} on "
                         f"the {len(names)} segments together, on none alone")
    return _checked(method, names, out), seconds
