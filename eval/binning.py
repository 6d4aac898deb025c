"""Statistics of errors binned by occlusion factor: the paper's low (O < 0.2) and moderate
(O >= 0.2) bins, and fine bins of width 0.1.

The bin rule: a case is binned on its O clipped to [0, 1] (O from real labels can fall slightly
below 0, or from rounding above 1); bins are lo <= O < hi, the last one including O = 1, so
every case lands in exactly one bin of each table. How many were clipped is reported.

A case whose method produced no pose (a miss) has an infinite error. Each bin reports n (every
case in it, misses included), how many of them are misses, and, over the cases with a pose:
mean with a 95% confidence interval (Student's t-interval on the mean:
mean +- t(0.975, k - 1) s / sqrt(k); none for k < 2) and median. An empty bin is reported with
n = 0 and NaN statistics, never dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from sim.core.bins import OCCLUSION_EDGES, clip_occlusion

#: (label, lo, hi): lo <= O < hi; the last bin includes O = 1. The fine bins share their edges
#: with sim-inspect's histograms.
PAPER_BINS = [("low", 0.0, 0.2), ("moderate", 0.2, 1.0)]
FINE_BINS = [(f"{lo:.1f}-{hi:.1f}", float(lo), float(hi))
             for lo, hi in zip(OCCLUSION_EDGES, OCCLUSION_EDGES[1:])]


@dataclass
class BinStats:
    """n: cases; no_output: of them, misses (infinite error); mean, ci95 (half width of the
    95% interval), median: over the n - no_output cases with a pose."""

    label: str
    lo: float
    hi: float
    n: int
    no_output: int
    mean: float
    ci95: float
    median: float


def describe(values: np.ndarray, label: str = "all", lo: float = 0.0, hi: float = 1.0
             ) -> BinStats:
    """Statistics of errors, ``inf`` for a miss."""
    v = np.asarray(values, float)
    produced = v[np.isfinite(v)]
    n, k = len(v), len(produced)
    if k == 0:
        return BinStats(label, lo, hi, n, n, math.nan, math.nan, math.nan)
    mean = float(produced.mean())
    ci = (float(stats.t.ppf(0.975, k - 1) * produced.std(ddof=1) / math.sqrt(k)) if k > 1
          else math.nan)
    return BinStats(label, lo, hi, n, n - k, mean, ci, float(np.median(produced)))


def in_bin(occlusion: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Which cases fall in [lo, hi) (up to and including 1 for the last bin), on clipped O."""
    o = clip_occlusion(occlusion)[0]
    return (o >= lo) & ((o < hi) | ((hi >= 1.0) & (o <= hi)))


def bin_errors(errors: np.ndarray, occlusion: np.ndarray,
               bins: list[tuple[str, float, float]]) -> list[BinStats]:
    """Statistics of ``errors`` per occlusion bin (in the order of ``bins``)."""
    errors = np.asarray(errors, float)
    return [describe(errors[in_bin(occlusion, lo, hi)], label, lo, hi) for label, lo, hi in bins]
