"""What occlusion control is asked for: per frame, a band of O and how to reach it.

``--occlusion LO:HI`` asks the same band of every frame; ``--occlusion-dist uniform:LO:HI``
stratifies levels over the range, one band of +-tolerance around each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, assert_never

import numpy as np

from sim.core.bins import OcclusionVariant
from sim.core.errors import ConfigError
from sim.core.flags import check_choice

#: how an occluder placed for one view stands: on the support, or in mid-air
Placement = Literal["resting", "floating"]
#: how occlusion control may place an occluder (``--occluder``): resting first, else floating
OccluderMode = Literal["auto", "resting", "floating"]
#: with ``--occluder auto``, views tried with resting occluders only, before floating ones
RESTING_FIRST = 4


@dataclass(frozen=True)
class OcclusionRequest:
    """The band [lo, hi] a frame's targets must fall in; ``level`` is the value aimed at
    (recorded as ``occlusion_target``); ``variant`` is the O controlled (``inframe`` or
    ``trunc``); ``occluder_mode`` how an occluder may be placed (``auto``, ``resting`` or
    ``floating``)."""

    lo: float
    hi: float
    level: float
    variant: OcclusionVariant = "inframe"
    occluder_mode: OccluderMode = "auto"

    def __post_init__(self):
        if not 0.0 <= self.lo <= self.level <= self.hi <= 1.0:
            raise ConfigError(f"--occlusion: expected 0 <= LO <= level <= HI <= 1, got "
                              f"{self.lo}:{self.hi} at level {self.level}")
        check_choice("--occlusion-variant", self.variant, OcclusionVariant, ConfigError)
        check_choice("--occluder", self.occluder_mode, OccluderMode, ConfigError)

    def contains(self, o: float) -> bool:
        return self.lo - 1e-9 <= o <= self.hi + 1e-9

    def distance(self, o: float) -> float:
        """How far O lies outside the band (0 inside)."""
        return max(self.lo - o, o - self.hi, 0.0)

    def placements(self, attempt: int) -> tuple[Placement, ...]:
        """Occluder placements tried in view ``attempt`` (from 1): ``auto`` tries resting ones
        alone for the first RESTING_FIRST views, then floating ones after them."""
        match self.occluder_mode:
            case "resting" | "floating":
                return (self.occluder_mode,)
            case "auto":
                return ("resting",) if attempt <= RESTING_FIRST else ("resting", "floating")
            case _:
                assert_never(self.occluder_mode)


def frame_requests(frames: int, rng: np.random.Generator, band: tuple[float, float] | None,
                   uniform: tuple[float, float] | None, tolerance: float,
                   variant: OcclusionVariant, occluder_mode: OccluderMode
                   ) -> list[OcclusionRequest] | None:
    """Per frame of a shard: the band (``--occlusion LO:HI``), or levels stratified over
    ``uniform`` (``--occlusion-dist uniform:LO:HI``: one level per 1/frames of the range, in
    random order, each with +-tolerance); None without occlusion control."""
    if band is not None:
        lo, hi = band
        return [OcclusionRequest(lo, hi, (lo + hi) / 2, variant, occluder_mode)] * frames
    if uniform is None:
        return None
    lo, hi = uniform
    levels = lo + (hi - lo) * (rng.permutation(frames) + rng.uniform(size=frames)) / frames
    return [OcclusionRequest(max(0.0, v - tolerance), min(1.0, v + tolerance), float(v),
                             variant, occluder_mode) for v in levels]
