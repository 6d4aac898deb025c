"""Typed results (eval/results.py), computed from scores worked by hand, and metrics.json's
layout read back."""

import math

import numpy as np
import pytest

from eval.results import ERROR_KEYS, ErrorSummary, Score, evaluation_result, summarise

IDENTITY = {"name": "035_power_drill", "asset_source": "builtin", "symmetry": {"kind": "none"}}


def scores() -> list[Score]:
    """pn: errors 1, 2 (O 0.1, 0.15: low), 4 and a miss (O 0.5, 0.95: moderate)."""
    common = dict(object="035_power_drill", group="", occluder="")
    made = [Score("pn", f"f{i}", occlusion=o, output=True, rot_err_deg=e, rot_err_sym_deg=e,
                  add_m=e / 100, adds_m=e / 200, t_err_m=0.0, **common)
            for i, (o, e) in enumerate([(0.1, 1.0), (0.15, 2.0), (0.5, 4.0)])]
    return made + [Score("pn", "f3", occlusion=0.95, output=False, **common)]


def test_bins_by_hand():
    s = summarise(scores(), "rot_err_deg")
    low, moderate = s.paper_bin("low"), s.paper_bin("moderate")
    assert (low.n, low.no_output, low.mean, low.median) == (2, 0, 1.5, 1.5)
    # t(0.975, 1) = 12.706; s = 0.7071; half width = 12.706 * 0.7071 / sqrt(2) = 6.353
    assert low.ci95 == pytest.approx(6.353, abs=1e-3)
    assert (moderate.n, moderate.no_output, moderate.mean) == (2, 1, 4.0)
    assert math.isnan(moderate.ci95)  # one case with a pose: no interval
    assert (s.all.n, s.all.no_output, s.all.mean) == (4, 1, pytest.approx(7 / 3))
    assert [b.n for b in s.bins.fine_bins] == [0, 2, 0, 0, 0, 1, 0, 0, 0, 1]
    # VOCap up to 180: errors 1, 2, 4 of n = 4 -> sum of (d_k - d_{k-1}) * k / n, last step
    # to the cap at 3 / 4
    assert s.vocap_auc_rotation_180 == pytest.approx(
        (1 * 0.25 + 1 * 0.5 + 2 * 0.75 + 176 * 0.75) / 180)
    with pytest.raises(KeyError, match="paper bin 'high'"):
        s.paper_bin("high")


def test_result_round_trips_through_json():
    result = evaluation_result(IDENTITY, "synthetic t", [0.1, 0.15, 0.5, 0.95], {"x": 0},
                               scores())
    assert result.error_keys == ("rot_err_deg",)  # no symmetry
    assert [m.method for m in result.methods] == ["pn"]
    data = result.to_json()
    assert data["cases"] == 4 and data["occlusion_clipped"] == {"below_0": 0, "above_1": 0}
    again = ErrorSummary.from_json(data["methods"]["pn"]["rot_err_deg"])
    assert again.to_json() == data["methods"]["pn"]["rot_err_deg"]
    assert again.paper_bin("low").mean == 1.5


def test_symmetric_objects_get_the_symmetry_aware_error_and_clipping_is_counted():
    symmetric = {**IDENTITY, "symmetry": {"kind": "discrete"}}
    result = evaluation_result(symmetric, "t", [-0.02, 0.15, 0.5, 1.01], {}, scores())
    assert result.error_keys == ("rot_err_deg", "rot_err_sym_deg")
    assert (result.clipped_below_0, result.clipped_above_1) == (1, 1)


def test_a_score_names_its_errors():
    s = scores()[3]
    assert all(np.isinf(s.error(k)) for k in ERROR_KEYS) and s.R_pred is None
    with pytest.raises(KeyError, match="rot_err: expected one of"):
        s.error("rot_err")
