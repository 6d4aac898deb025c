"""Statistics of errors binned by occlusion factor: the paper's low (O < 0.2) and moderate
(O >= 0.2) bins, and fine bins of width 0.1.

Each bin reports n, mean with a 95% confidence interval (Student's t-interval on the mean:
mean +- t(0.975, n - 1) s / sqrt(n); none for n < 2) and median. An empty bin is reported with
n = 0 and NaN statistics, never dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: (label, lo, hi): lo <= O < hi; the last bin includes O = 1.
PAPER_BINS = [("low", 0.0, 0.2), ("moderate", 0.2, 1.0)]
FINE_BINS = [(f"{lo:.1f}-{lo + 0.1:.1f}", lo, lo + 0.1) for lo in np.round(np.arange(0, 1, 0.1), 1)]


@dataclass
class BinStats:
    label: str
    lo: float
    hi: float
    n: int
    mean: float
    ci95: float  # half width of the 95% interval
    median: float


def describe(values: np.ndarray, label: str = "all", lo: float = 0.0, hi: float = 1.0
             ) -> BinStats:
    v = np.asarray(values, float)
    n = len(v)
    if n == 0:
        return BinStats(label, lo, hi, 0, math.nan, math.nan, math.nan)
    mean = float(v.mean())
    ci = (float(stats.t.ppf(0.975, n - 1) * v.std(ddof=1) / math.sqrt(n)) if n > 1
          else math.nan)
    return BinStats(label, lo, hi, n, mean, ci, float(np.median(v)))


def in_bin(occlusion: np.ndarray, lo: float, hi: float) -> np.ndarray:
    o = np.asarray(occlusion, float)
    return (o >= lo) & ((o < hi) | ((hi >= 1.0) & (o <= hi)))


def bin_errors(errors: np.ndarray, occlusion: np.ndarray,
               bins: list[tuple[str, float, float]]) -> list[BinStats]:
    """Statistics of ``errors`` per occlusion bin (in the order of ``bins``)."""
    errors = np.asarray(errors, float)
    return [describe(errors[in_bin(occlusion, lo, hi)], label, lo, hi) for label, lo, hi in bins]
