"""BOP's scores of one method, summarised: which cases it got right at each threshold
(``Correct``, computed by eval/bop_scores.py), and the recalls and average recalls over all
cases and per occlusion bin (eval/binning.py's bins on clipped O) that metrics.json's
``methods[NAME]["bop"]`` and report.md show.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from eval import bop_errors as be
from eval.binning import FINE_BINS, PAPER_BINS, in_bin


@dataclass(frozen=True)
class Correct:
    """Which cases a method got right, per threshold: mssd (N, 10), mspd (N, 10), vsd
    (N, 10 taus, 10 thresholds) booleans (vsd None when not computed); re (N,) degrees and
    te (N,) metres of each case's assigned estimate (``inf`` for a miss)."""

    mssd: np.ndarray
    mspd: np.ndarray
    vsd: np.ndarray | None
    re: np.ndarray
    te: np.ndarray


@dataclass(frozen=True)
class BOPRecalls:
    """BOP's scores of one method over the cases of one bin (lo <= O < hi, on clipped O):
    n cases; ar = mean(ar_vsd, ar_mssd, ar_mspd), each the mean recall over its thresholds;
    ar_vsd and ar NaN when VSD was not computed; every score NaN for an empty bin. re and te:
    medians of the assigned estimates' errors (degrees, metres; ``inf`` when more than half
    are misses)."""

    label: str
    lo: float
    hi: float
    n: int
    ar: float
    ar_vsd: float
    ar_mssd: float
    ar_mspd: float
    re_median_deg: float
    te_median_m: float


def recalls(ok: Correct, mask: np.ndarray, label: str = "all", lo: float = 0.0,
            hi: float = 1.0) -> BOPRecalls:
    """The scores of the cases ``mask`` selects (N,) bool."""
    n = int(mask.sum())
    if n == 0:
        return BOPRecalls(label, lo, hi, 0, *[math.nan] * 6)
    ar_mssd = float(ok.mssd[mask].mean())
    ar_mspd = float(ok.mspd[mask].mean())
    ar_vsd = float(ok.vsd[mask].mean()) if ok.vsd is not None else math.nan
    return BOPRecalls(label, lo, hi, n, (ar_vsd + ar_mssd + ar_mspd) / 3, ar_vsd, ar_mssd,
                      ar_mspd, float(np.median(ok.re[mask])), float(np.median(ok.te[mask])))


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class BOPSummary:
    """One method's BOP scores: over all cases, the paper's bins, bins of 0.1 of clipped O,
    and the recall at each threshold over all cases (``recall_vsd``: per tau, then threshold)."""

    all: BOPRecalls
    paper_bins: tuple[BOPRecalls, ...]
    fine_bins: tuple[BOPRecalls, ...]
    recall_mssd: tuple[float, ...]
    recall_mspd: tuple[float, ...]
    recall_vsd: tuple[tuple[float, ...], ...] | None

    def paper_bin(self, label: str) -> BOPRecalls:
        return next(b for b in self.paper_bins if b.label == label)

    def to_json(self) -> dict:
        """``methods[NAME]["bop"]`` of metrics.json: the overall scores at the top level (ar,
        ar_vsd, ar_mssd, ar_mspd, n, ...), ``paper_bins`` and ``fine_bins`` lists of the same,
        the per-threshold recalls and the thresholds; NaN and inf as null."""
        def row(b: BOPRecalls) -> dict:
            return {k: _finite(v) if isinstance(v, float) else v for k, v in asdict(b).items()}

        return {**row(self.all), "paper_bins": [row(b) for b in self.paper_bins],
                "fine_bins": [row(b) for b in self.fine_bins],
                "recall_mssd": list(self.recall_mssd), "recall_mspd": list(self.recall_mspd),
                "recall_vsd": None if self.recall_vsd is None else [list(r) for r in
                                                                     self.recall_vsd],
                "thresholds": {"mssd_diameter": be.MSSD_THRESHOLDS.round(2).tolist(),
                               "mspd_px_at_640": be.MSPD_THRESHOLDS.tolist(),
                               "vsd_tau_diameter": be.VSD_TAUS.round(2).tolist(),
                               "vsd_error": be.VSD_THRESHOLDS.round(2).tolist()}}


def summarise(ok: Correct, occlusion: np.ndarray) -> BOPSummary:
    """A method's BOPSummary from its Correct and the cases' O (N,)."""
    every = np.ones(len(occlusion), bool)
    return BOPSummary(
        recalls(ok, every),
        tuple(recalls(ok, in_bin(occlusion, lo, hi), label, lo, hi) for label, lo, hi in
              PAPER_BINS),
        tuple(recalls(ok, in_bin(occlusion, lo, hi), label, lo, hi) for label, lo, hi in
              FINE_BINS),
        tuple(ok.mssd.mean(axis=0).tolist()), tuple(ok.mspd.mean(axis=0).tolist()),
        None if ok.vsd is None else tuple(tuple(r) for r in ok.vsd.mean(axis=0).tolist()))
