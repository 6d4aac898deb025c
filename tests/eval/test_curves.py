"""eval/curves.py: a run's curve counts the samples seen cumulatively, and the figure is
written where asked (its folder made)."""

from __future__ import annotations

import numpy as np

from eval.curves import learning_curve, plot_learning_curves

HISTORY = [{"samples": 100, "val_error_deg": 90.0, "train_loss_deg": 80.0},
           {"samples": 120, "val_error_deg": 60.0, "train_loss_deg": 50.0},
           {"samples": 100, "val_error_deg": 40.0, "train_loss_deg": 45.0}]


def test_a_curve_counts_the_samples_seen_cumulatively():
    curve = learning_curve("pn", HISTORY)
    assert curve.samples_seen.tolist() == [100, 220, 320]
    np.testing.assert_array_equal(curve.val_error_deg, [90.0, 60.0, 40.0])
    np.testing.assert_array_equal(curve.train_loss_deg, [80.0, 50.0, 45.0])


def test_the_figure_is_written_into_a_new_folder(tmp_path):
    path = tmp_path / "new" / "curves.png"
    plot_learning_curves([("pn", HISTORY), ("dg", HISTORY[:2])], path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
