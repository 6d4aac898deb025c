"""The depth sensor models of ``--depth-noise``, by name, for the generator and its manifest.

- ``none``: the rendered depth as it is;
- ``edge-dropout``: sim/annotate/depth_noise.py (axial noise, random drops at depth edges and
  grazing angles; the only model before ``structured-light``, which datasets recorded as
  ``depth_noise: true``);
- ``structured-light``: sim/annotate/structured_light.py (shadows beside near surfaces, holes on
  dark surfaces, disparity quantisation, correlated axial noise; fitted to real frames; its
  parameters hold its ``version``, 2, for version 1's datasets record none).

Every model has a ``name``, ``params()`` (its parameters, a JSON-able dict), ``uses_colour``
and ``apply(depth, K, rng, colour=None)``: (H, W) float32 metres -> (H, W) float32 metres.
"""

from __future__ import annotations

from typing import Literal, Protocol, get_args

import numpy as np

from sim.core.camera import Intrinsics

DepthNoiseName = Literal["none", "edge-dropout", "structured-light"]
DEPTH_NOISE_MODELS: tuple[str, ...] = get_args(DepthNoiseName)


class DepthModel(Protocol):
    name: str
    uses_colour: bool

    def params(self) -> dict: ...

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator,
              colour: np.ndarray | None = None) -> np.ndarray: ...


class NoDepthNoise:
    """The rendered depth unchanged."""

    name = "none"
    uses_colour = False

    def params(self) -> dict:
        return {}

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator,
              colour: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(depth, np.float32)


def depth_noise_model(name: str) -> DepthModel:
    """The model called ``name`` (one of DEPTH_NOISE_MODELS), with its default parameters;
    ValueError for another name. (The models are imported here, not with this module: the
    generator's config and flags read the names without OpenCV's import, 0.2 s.)"""
    from sim.annotate.depth_noise import DepthNoise
    from sim.annotate.structured_light import StructuredLight

    models = {"none": NoDepthNoise, "edge-dropout": DepthNoise,
              "structured-light": StructuredLight}
    if name not in models:
        raise ValueError(f"depth noise model: expected one of {', '.join(DEPTH_NOISE_MODELS)}, "
                         f"got {name!r}")
    return models[name]()


def describe(name: str) -> dict:
    """``{"name": ..., "params": {...}}`` of the model called ``name``: what the manifest
    records."""
    model = depth_noise_model(name)
    return {"name": model.name, "params": model.params()}
