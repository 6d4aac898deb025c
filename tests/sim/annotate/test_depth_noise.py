"""The edge-dropout model keeps its output for a seed: datasets made with it (``depth_noise:
true``) keep their meaning though its geometry now runs in float32."""

from __future__ import annotations

import numpy as np

from sim.annotate.depth_noise import DepthNoise
from sim.core.camera import Intrinsics


def test_edge_dropout_output_is_pinned():
    """The figures of the float64 implementation before the rewrite, same scene and seed: a
    steep plane (grazing), a disc 15 cm in front (edges), a strip without depth."""
    v, u = np.mgrid[0:120, 0:160].astype(np.float32)
    z = (0.8 + 0.004 * u).astype(np.float32)
    z[(u - 80) ** 2 + (v - 60) ** 2 < 30 ** 2] -= 0.15
    z[:, :10] = 0
    out = DepthNoise().apply(z, Intrinsics.ycbv(), np.random.default_rng(7))
    assert out.dtype == np.float32 and int((out == 0).sum()) == 4989
    assert abs(float(out.astype(np.float64).sum()) - 16649.1411780715) < 1e-6
    np.testing.assert_array_equal(out[60, 40:44], np.float32([0.96093774, 0.9612748, 0.96431386,
                                                              0.9752811]))
    assert DepthNoise().name == "edge-dropout" and DepthNoise().params()["edge_drop"] == 0.7
