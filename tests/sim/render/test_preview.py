"""Turntable previews (sim/render/preview.py): tiles of the object on a grey background."""

import numpy as np

from sim.assets import load_catalog
from sim.render.preview import turntable


def test_turntable_shows_the_object_in_every_tile():
    drill = load_catalog().get("drill")
    sheet = turntable(drill, views=3, size=(160, 120))
    assert sheet.shape == (120, 480, 3) and sheet.dtype == np.uint8
    background = np.array([0.92 * 255] * 3)
    for i in range(3):
        tile = sheet[30:100, 160 * i:160 * (i + 1)]  # below the title, above the label
        differs = np.abs(tile.astype(float) - background).max(axis=2) > 30
        assert 0.02 < differs.mean() < 0.9, i  # the object fills part of the tile
