"""Figure-4 overlays (eval/overlay.py): the pinhole projection by hand, and which cases are
drawn (best, median, worst of each bin; misses never)."""

import numpy as np

from eval.overlay import pick_cases, project
from eval.results import Score


def test_project_by_hand():
    K = np.array([[500.0, 0, 320], [0, 400.0, 240], [0, 0, 1]])
    uv = project(np.array([[0.1, -0.2, 2.0], [0.0, 0.0, 1.0]]), K)
    np.testing.assert_allclose(uv, [[345.0, 200.0], [320.0, 240.0]])


def test_picks_best_median_worst_per_bin_and_skips_misses():
    def score(i, o, e, output=True):
        return Score("pn", f"f{i}", "", "", "drill", o, output, e, e)

    scores = [score(0, 0.05, 9.0), score(1, 0.02, 1.0), score(2, 0.07, 5.0),
              score(3, 0.35, 2.0), score(4, 0.36, 0.0, output=False)]
    picks = pick_cases(scores)
    assert [(label, kind, s.frame_id) for label, kind, s in picks] == [
        ("0.0-0.1", "best", "f1"), ("0.0-0.1", "median", "f2"), ("0.0-0.1", "worst", "f0"),
        ("0.3-0.4", "best", "f3"), ("0.3-0.4", "median", "f3"), ("0.3-0.4", "worst", "f3")]
