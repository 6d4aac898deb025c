"""Recalls and average recalls of a method, overall and per occlusion bin, as metrics.json
holds them."""

from __future__ import annotations

import json
import math

import numpy as np

from eval.bop_summary import Correct, recalls, summarise


def correct_of(n: int, right: int, vsd: bool = True) -> Correct:
    """The first ``right`` of n cases right at every threshold, the others at none."""
    ok = np.zeros(n, bool)
    ok[:right] = True
    return Correct(np.repeat(ok[:, None], 10, 1), np.repeat(ok[:, None], 10, 1),
                   np.broadcast_to(ok[:, None, None], (n, 10, 10)).copy() if vsd else None,
                   np.where(ok, 1.0, math.inf), np.where(ok, 0.001, math.inf))


def test_ar_is_the_mean_of_the_three_average_recalls_per_bin():
    ok = correct_of(4, 3)
    ok.mspd[0, :5] = False  # the first case is wrong at half the MSPD thresholds
    occlusion = np.array([0.0, 0.1, 0.5, 0.9])
    s = summarise(ok, occlusion)
    assert s.all.n == 4 and s.all.ar_mssd == 0.75 and s.all.ar_vsd == 0.75
    assert s.all.ar_mspd == (0.5 + 1 + 1) / 4
    assert s.all.ar == (0.75 + 0.75 + 0.625) / 3
    low, moderate = s.paper_bin("low"), s.paper_bin("moderate")
    assert (low.n, moderate.n) == (2, 2) and moderate.ar_mssd == 0.5
    assert s.recall_mssd == (0.75,) * 10 and s.recall_mspd[0] == 0.5
    assert [b.n for b in s.fine_bins] == [1, 1, 0, 0, 0, 1, 0, 0, 0, 1]
    assert math.isnan(s.fine_bins[2].ar)
    assert s.all.re_median_deg == 1.0  # three of four at 1 degree, one miss


def test_the_json_layout():
    d = summarise(correct_of(2, 1), np.array([0.0, 0.5])).to_json()
    for key in ("ar", "ar_vsd", "ar_mssd", "ar_mspd", "n", "paper_bins", "fine_bins"):
        assert key in d
    assert [b["label"] for b in d["paper_bins"]] == ["low", "moderate"]
    assert d["fine_bins"][3]["ar"] is None  # NaN as null
    assert d["thresholds"]["mspd_px_at_640"] == [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
    json.dumps(d, allow_nan=False)


def test_without_vsd_ar_is_not_given():
    r = recalls(correct_of(2, 2, vsd=False), np.ones(2, bool))
    assert r.ar_mssd == 1 and math.isnan(r.ar_vsd) and math.isnan(r.ar)
