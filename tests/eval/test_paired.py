"""eval/paired.py against values worked out by hand."""

import numpy as np
import pytest
from scipy import stats

from eval.paired import paired_bins, paired_difference


def test_paired_difference_by_hand():
    # d = b - a = [1, 0, 2, -1]: mean 0.5; B better on 1 of 4; wins 1, losses 2 (one tie):
    # the sign test's p is P(|X - 1.5| >= 0.5), X ~ Bin(3, 1/2), which is 1.
    r = paired_difference([1.0, 2.0, 3.0, 4.0], [2.0, 2.0, 5.0, 3.0])
    assert (r.n, r.mean_a, r.mean_b, r.diff) == (4, 2.5, 3.0, 0.5)
    assert r.b_better == 0.25 and r.sign_p == pytest.approx(1.0)
    # a bootstrap mean of the four differences lies within their range
    assert -1.0 <= r.ci_lo <= 0.5 <= r.ci_hi <= 2.0
    assert r.verdict == "too few cases"  # four pairs: figures, but no verdict


def test_a_constant_difference_has_a_point_interval_and_a_verdict():
    a = np.linspace(1.0, 50.0, 40)
    r = paired_difference(a, a - 2.0)
    assert r.diff == pytest.approx(-2.0)
    assert r.ci_lo == pytest.approx(-2.0) and r.ci_hi == pytest.approx(-2.0)
    assert r.b_better == 1.0 and r.sign_p == pytest.approx(2 * 0.5 ** 40)
    assert r.verdict == "B better"
    assert paired_difference(a, a + 1.0).verdict == "B worse"


def test_pairing_resolves_what_the_spread_of_the_cases_hides():
    """Heavy-tailed errors shared by both methods, B worse by 1 degree on every case: the
    two bins' means differ by far less than their spread, the paired interval excludes 0."""
    rng = np.random.default_rng(3)
    a = rng.lognormal(1.5, 1.2, 300)
    b = a + 1.0 + rng.normal(0, 0.3, 300)
    r = paired_difference(a, b)
    assert a.std() > 5 and r.ci_lo > 0 and r.verdict == "B worse"
    assert stats.ttest_ind(a, b).pvalue > 0.05  # unpaired, the same difference is noise


def test_misses_are_left_out_and_bins_follow_the_binning_rule():
    a = np.array([1.0, np.inf, 3.0, 5.0, 7.0])
    b = np.array([2.0, 1.0, np.inf, 4.0, 9.0])
    occlusion = np.array([0.1, 0.1, 0.5, 0.5, 1.02])  # 1.02 clips to 1, the last bin's
    low, moderate = paired_bins(a, b, occlusion, [("low", 0.0, 0.2), ("moderate", 0.2, 1.0)])
    assert (low.n, low.diff, low.misses_a, low.misses_b) == (1, 1.0, 1, 0)
    assert (moderate.n, moderate.diff, moderate.b_better) == (2, 0.5, 0.5)
    assert (moderate.misses_a, moderate.misses_b) == (0, 1)
    empty = paired_difference(np.array([np.inf]), np.array([1.0]))
    assert empty.n == 0 and np.isnan(empty.diff) and empty.verdict == "too few cases"


def test_a_verdict_needs_enough_pairs_and_the_interval_does_not_depend_on_the_chunking():
    a = np.arange(40.0)
    assert paired_difference(a[:19], a[:19] + 1).verdict == "too few cases"
    assert paired_difference(a[:20], a[:20] + 1).verdict == "B worse"
    rng = np.random.default_rng(0)
    x, y = rng.normal(0, 1, 200), rng.normal(0.1, 1, 200)
    # 10,000 resamples in chunks against 501 (two chunks, the second of one resample)
    full, odd = paired_difference(x, y), paired_difference(x, y, resamples=501)
    assert abs(full.ci_lo - odd.ci_lo) < 0.05 and abs(full.ci_hi - odd.ci_hi) < 0.05


def test_mismatched_shapes_are_refused():
    with pytest.raises(ValueError, match=r"two \(k,\) arrays"):
        paired_difference(np.zeros(3), np.zeros(4))
