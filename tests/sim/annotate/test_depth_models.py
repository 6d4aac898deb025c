"""The depth sensor models by name: what the manifest records."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.annotate.depth_models import DEPTH_NOISE_MODELS, depth_noise_model, describe
from sim.annotate.depth_noise import DepthNoise
from sim.annotate.structured_light import StructuredLight
from sim.core.camera import Intrinsics


def test_every_name_gives_its_model_with_json_params():
    assert DEPTH_NOISE_MODELS == ("none", "edge-dropout", "structured-light")
    for name in DEPTH_NOISE_MODELS:
        model = depth_noise_model(name)
        assert model.name == name
        assert json.loads(json.dumps(describe(name))) == {"name": name, "params": model.params()}
    assert isinstance(depth_noise_model("edge-dropout"), DepthNoise)
    assert describe("structured-light")["params"] == StructuredLight().params()
    with pytest.raises(ValueError, match="expected one of none, edge-dropout, structured-light"):
        depth_noise_model("kinect")


def test_none_leaves_the_depth_as_it_is():
    z = np.random.default_rng(0).uniform(0.5, 2.0, (4, 5)).astype(np.float32)
    out = depth_noise_model("none").apply(z, Intrinsics.ycbv(), np.random.default_rng(0))
    np.testing.assert_array_equal(out, z)
