"""Occlusion bins: the edges every histogram and every table by O uses, the clipping, and the
name of each O variant."""

from __future__ import annotations

from typing import Literal

import numpy as np

#: which O: in-frame (the paper's: the silhouette inside the image) or truncation-aware (the
#: whole silhouette, on a canvas 3x the image: BOP's 1 - visib_fract)
OcclusionVariant = Literal["inframe", "trunc"]

#: Occlusion bin edges: bins lo <= O < hi, the last one including O = 1, on O clipped to
#: [0, 1]; eval's fine bins are these (eval/binning.py).
OCCLUSION_EDGES = np.round(np.linspace(0.0, 1.0, 11), 1)


def clip_occlusion(occlusion: np.ndarray) -> tuple[np.ndarray, int]:
    """O clipped to [0, 1] (what the histograms count), and how many were outside."""
    o = np.asarray(occlusion, float)
    return np.clip(o, 0.0, 1.0), int(np.count_nonzero((o < 0.0) | (o > 1.0)))
