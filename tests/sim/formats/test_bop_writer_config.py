"""The BOP writer's options and box rule (sim/formats/bop_writer.py)."""

import pytest

from sim.core.errors import ExportError
from sim.formats.bop_writer import BOPExportConfig, bop_box


def test_options_are_checked():
    assert BOPExportConfig().rgb_ext == ".jpg"  # train_pbr: BlenderProc writes JPEG
    assert BOPExportConfig(split="test").rgb_ext == ".png"
    with pytest.raises(ExportError, match="--frames-per-scene: expected a positive count"):
        BOPExportConfig(frames_per_scene=0)
    with pytest.raises(ExportError, match="--split: expected a folder name"):
        BOPExportConfig(split="a/b")


def test_boxes_in_bop_toolkits_convention():
    """bop_toolkit's calc_2d_bbox gives (x, y, x_max - x, y_max - y): one less than our pixel
    counts; an empty box is [-1, -1, -1, -1]."""
    assert bop_box((10, 20, 5, 3)) == [10, 20, 4, 2]
    assert bop_box((-1, -1, 0, 0)) == [-1, -1, -1, -1]
