"""The overlay: the visible mask tinted, the silhouette outlined, the rest untouched."""

from __future__ import annotations

import numpy as np

from sim.label.overlay import OUTLINE, fit_overlay


def test_visible_pixels_are_tinted_and_the_outline_drawn():
    rgb = np.full((40, 60, 3), 100, np.uint8)
    full = np.zeros((40, 60), bool)
    full[10:30, 20:40] = True
    visible = np.zeros((40, 60), bool)
    visible[15:25, 25:35] = True
    out = fit_overlay(rgb, full, visible, "drill")
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert (out[20, 30] == [55, 145, 55]).all()  # 0.55 x 100 + 0.45 x (0, 200, 0)
    assert tuple(out[10, 30]) == OUTLINE and tuple(out[29, 30]) == OUTLINE  # the border
    assert (out[35, 5] == 100).all() and (out[20, 22] == 100).all()  # outside, inside untinted
