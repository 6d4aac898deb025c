"""Two methods on the same cases: is B better than A, per occlusion bin, beyond the noise?

Per bin (``eval.binning``'s rule: O clipped to [0, 1], lo <= O < hi, the last bin including
O = 1), over the cases where both methods produced a pose:

- ``diff``: the mean of the paired differences d = err_B - err_A (degrees; negative: B better),
  with a 95% percentile-bootstrap interval (Efron & Tibshirani 1993, ch. 13: resample the
  cases with replacement, ``resamples`` times, and take the 2.5th and 97.5th percentiles of the
  resampled means). Pairing removes the case-to-case spread that the two methods share, which
  is most of it: rotation errors are heavy-tailed, and an unpaired comparison of two bin means
  at n of a few hundred cannot resolve a degree.
- ``b_better``: the share of cases with err_B < err_A, and ``sign_p``, the two-sided exact
  sign test of "B as often better as worse" (scipy's ``binomtest`` on the wins among the
  non-tied cases): a median-like verdict that the tail of a few failed cases cannot swing.

A bin of fewer than ``MIN_CASES`` pairs gets its figures but no verdict: a bootstrap of a
handful of cases says nothing. The interval is a percentile one, which covers less than 95 %
for heavy tails at small n (the top bins of O, n of 50-100): read it as nominal there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from eval.binning import in_bin
from eval.results import json_fields
from eval.samples import SamplesError, read_samples

BOOTSTRAP_RESAMPLES = 10_000
MIN_CASES = 20  # pairs a bin needs for a verdict
_CHUNK = 500  # resamples drawn at a time: a (500, n) index array, not (10,000, n)


@dataclass(frozen=True)
class PairedDifference:
    """One bin: n paired cases (both with a pose), the misses of each method among the bin's
    cases (left out of the pairs), the two means (deg), the mean difference B - A (deg) and
    its 95% bootstrap interval, the share of cases where B is better, and the sign test's p.
    Statistics are NaN for an empty bin."""

    label: str
    lo: float
    hi: float
    n: int
    misses_a: int
    misses_b: int
    mean_a: float
    mean_b: float
    diff: float
    ci_lo: float
    ci_hi: float
    b_better: float
    sign_p: float

    @property
    def verdict(self) -> str:
        """What the interval says: B better, B worse, or no difference resolved."""
        if self.n < MIN_CASES:
            return "too few cases"
        if self.ci_hi < 0:
            return "B better"
        if self.ci_lo > 0:
            return "B worse"
        return "not resolved"

    def to_json(self) -> dict:
        """The fields and the verdict, NaN as None (JSON has no NaN)."""
        return json_fields(self) | {"verdict": self.verdict}


def paired_difference(err_a: np.ndarray, err_b: np.ndarray, label: str = "all",
                      lo: float = 0.0, hi: float = 1.0,
                      resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> PairedDifference:
    """The paired statistics of (k,) errors ``err_a`` and ``err_b`` of the same k cases
    (``inf`` for a miss; a case either method missed is left out)."""
    a, b = np.asarray(err_a, float), np.asarray(err_b, float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired errors must be two (k,) arrays, got {a.shape} and {b.shape}")
    misses = int(np.count_nonzero(~np.isfinite(a))), int(np.count_nonzero(~np.isfinite(b)))
    both = np.isfinite(a) & np.isfinite(b)
    a, b = a[both], b[both]
    n = len(a)
    if n == 0:
        return PairedDifference(label, lo, hi, 0, *misses, *[math.nan] * 7)
    d = b - a
    rng = np.random.default_rng(seed)
    means = np.concatenate([d[rng.integers(0, n, (min(_CHUNK, resamples - start), n))].mean(1)
                            for start in range(0, resamples, _CHUNK)])
    wins, losses = int(np.count_nonzero(d < 0)), int(np.count_nonzero(d > 0))
    sign_p = stats.binomtest(wins, wins + losses).pvalue if wins + losses else 1.0
    return PairedDifference(label, lo, hi, n, *misses, float(a.mean()), float(b.mean()),
                            float(d.mean()),
                            float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5)),
                            wins / n, float(sign_p))


def paired_bins(err_a: np.ndarray, err_b: np.ndarray, occlusion: np.ndarray,
                bins: list[tuple[str, float, float]], resamples: int = BOOTSTRAP_RESAMPLES,
                seed: int = 0) -> list[PairedDifference]:
    """``paired_difference`` in each (label, lo, hi) occlusion bin of the (k,) cases."""
    a, b = np.asarray(err_a, float), np.asarray(err_b, float)
    return [paired_difference(a[m], b[m], label, lo, hi, resamples, seed)
            for label, lo, hi in bins for m in [in_bin(occlusion, lo, hi)]]


class PairingError(ValueError):
    """A samples.csv that cannot be read or paired: names the file and what was expected."""


CaseKey = tuple[str, str]  # (frame_id, group)


def read_errors(path: Path, method: str | None, flag: str, error: str = "rot_err_deg"
                ) -> tuple[str, dict[CaseKey, tuple[float, float]]]:
    """(method, {(frame_id, group): (occlusion, the error named ``error``, degrees)}) of one
    samples.csv."""
    try:
        scores = read_samples(path, method)
    except SamplesError as exc:
        raise PairingError(f"{flag} {exc}") from exc
    cases = {(s.frame_id, s.group): (s.occlusion, s.error(error)) for s in scores}
    if len(cases) != len(scores):
        raise PairingError(f"{flag} {path}: method {scores[0].method!r} has "
                           f"{len(scores) - len(cases)} repeated (frame_id, group) cases")
    return scores[0].method, cases


def check_same_cases(a: dict[CaseKey, tuple[float, float]], b: dict[CaseKey, tuple[float, float]],
                     path_a: Path, path_b: Path) -> None:
    """PairingError unless the two files hold the same cases."""
    if a.keys() != b.keys():
        raise PairingError(f"{path_a} and {path_b}: not the same cases "
                           f"({len(a.keys() ^ b.keys())} cases in one only)")


def check_output_folders(outputs: dict[str, Path | None]) -> None:
    """PairingError naming the first flag whose file would go into a missing folder."""
    for flag, out in outputs.items():
        if out and not out.parent.is_dir():
            raise PairingError(f"{flag} {out}: its folder does not exist")
