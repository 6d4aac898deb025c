"""The model interface: loading a factory by name, and a model that raises, returns the wrong
shape or a rotation that is not finite named with its case."""

from __future__ import annotations

import numpy as np
import pytest

from eval.method import ModelError, checkpoint_model, load_factory, make_model, predict_all
from learn.predict import Predictor

SEGMENTS = [np.random.default_rng(i).normal(size=(20 + i, 3)) for i in range(3)]
NAMES = ["a.h5:0", "a.h5:1", "a.h5:2"]


def identities(segments):
    return np.stack([np.eye(3)] * len(segments))


def test_a_factory_is_loaded_by_module_or_file_and_name():
    for spec in ("examples.principal_axes:factory", "examples/principal_axes.py:factory"):
        predict = load_factory(spec)("035_power_drill", np.zeros((10, 3), np.float32))
        assert callable(predict)


@pytest.mark.parametrize("spec, message", [
    ("examples.principal_axes", "expected package.module:factory"),
    ("examples/none.py:factory", "cannot import examples/none.py (FileNotFoundError"),
    ("no_such_module_xyz:factory", "cannot import no_such_module_xyz (ModuleNotFoundError"),
    ("examples.principal_axes:nothing", "has no callable nothing"),
    ("examples.principal_axes:FLIPS", "has no callable FLIPS"),
])
def test_a_bad_name_is_one_line(spec, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(")):
        load_factory(spec)


def test_a_factory_that_raises_or_returns_no_callable(tmp_path, monkeypatch):
    (tmp_path / "factories_for_test.py").write_text(
        "def broken(name, points):\n    raise RuntimeError('no weights here')\n"
        "def nothing(name, points):\n    return 3\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelError, match="the factory raised RuntimeError: no weights here"):
        make_model("factories_for_test:broken", "035_power_drill", np.zeros((3, 3)))
    with pytest.raises(ModelError, match="returned int, not a callable"):
        make_model("factories_for_test:nothing", "035_power_drill", np.zeros((3, 3)))


def test_predictions_come_back_checked_with_the_time():
    seen = []

    def model(segments):
        seen.append([s.dtype for s in segments])
        return identities(segments)

    R, seconds = predict_all("m", model, SEGMENTS, NAMES)
    assert R.shape == (3, 3, 3) and seconds >= 0 and seen == [[np.float32] * 3]


def test_a_model_that_raises_on_one_case_is_named_with_it():
    def model(segments):
        if any(len(s) == 21 for s in segments):
            raise ValueError("too many points")
        return identities(segments)

    with pytest.raises(ModelError) as err:
        predict_all("mine", model, SEGMENTS, NAMES)
    assert str(err.value) == "mine: predict raised ValueError: too many points on case a.h5:1"


def test_a_wrong_shape_and_nan_are_named_with_the_case():
    def flat(segments):
        return np.zeros((len(segments), 9)) if len(segments) > 1 or len(segments[0]) == 22 \
            else identities(segments)

    with pytest.raises(ModelError, match=r"mine: predict returned shape \(1, 9\) for case "
                                         r"a.h5:2; expected \(1, 3, 3\)"):
        predict_all("mine", flat, SEGMENTS, NAMES)

    def nan(segments):
        R = identities(segments)
        R[1:, 0, 0] = np.nan
        return R

    with pytest.raises(ModelError, match="not finite for case a.h5:1"):
        predict_all("mine", nan, SEGMENTS, NAMES)


def test_a_checkpoint_goes_through_the_same_interface(tiny_runs):
    predictor = Predictor.load(tiny_runs["pn"])
    model = checkpoint_model(predictor, seed=3)
    R, _ = predict_all("pn", model, SEGMENTS, NAMES)
    assert np.allclose(R, predictor.predict(SEGMENTS, seed=3), atol=1e-6)
