"""report.md's rendering (eval/markdown.py): cells worked by hand, the template filled in."""

import math

from eval.binning import BinStats
from eval.markdown import cell, occluder_counts, report_markdown
from eval.results import Score, evaluation_result


def test_cells():
    assert cell(BinStats("low", 0, 0.2, 5, 1, 3.14159, 0.5, 3.0)) == "3.1 ± 0.5 (5; 1 no output)"
    assert cell(BinStats("low", 0, 0.2, 1, 0, 2.0, math.nan, 2.0)) == "2.0 (1)"
    assert cell(BinStats("low", 0, 0.2, 0, 0, math.nan, math.nan, math.nan)) == "- (0)"
    assert cell(BinStats("low", 0, 0.2, 2, 2, math.nan, math.nan, math.nan)) == \
        "- (2; 2 no output)"


def test_occluder_counts_by_level():
    cases = [("O=0.40", "none"), ("O=0.40", "resting"), ("O=0.40", "resting"), ("O=0.20", "")]
    assert occluder_counts(cases) == ("Occluders placed by occlusion control (target "
                                      "instances): O=0.40: 1 none, 2 resting (per frame in "
                                      "samples.csv, column occluder).")
    assert occluder_counts([("", "")]) == ""


def test_the_report_fills_every_placeholder():
    score = Score("pn", "f0", "", "", "035_power_drill", 0.1, True, 3.0, 3.0, 0.01, 0.01, 0.0)
    identity = {"name": "035_power_drill", "asset_source": "builtin",
                "symmetry": {"kind": "none"}}
    result = evaluation_result(identity, "synthetic t", [0.1], {"target absent": 2}, [score])
    text = report_markdown(result, [("", "")], {"pn": "overlays_0.png"})
    assert "$" not in text
    assert text.startswith("# Rotation error by occlusion: 035_power_drill\n")
    assert "Test data: synthetic t; 1 target instances; skipped: 2 target absent." in text
    assert "| pn | 3.0 (1) | - (0) | 3.0 (1) | 3.0 | 0 |" in text
    assert "![overlays pn](overlays_0.png)" in text
