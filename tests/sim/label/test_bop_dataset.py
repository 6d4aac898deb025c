"""Image ids from frame numbers, and an output folder that already holds files refused."""

from __future__ import annotations

import pytest

from sim.label.bop_dataset import check_out, image_id
from sim.label.frames import LabelError


def test_a_frame_number_is_its_image_id():
    assert image_id("000001") == 1 and image_id("0420") == 420
    with pytest.raises(LabelError, match="frame 'left': expected a frame number"):
        image_id("left")


def test_an_output_folder_with_files_is_refused(tmp_path):
    check_out(tmp_path / "new")  # missing: fine
    (tmp_path / "empty").mkdir()
    check_out(tmp_path / "empty")  # empty: fine
    (tmp_path / "empty" / "scene_gt.json").write_text("{}")
    with pytest.raises(LabelError, match="--out .*empty: not empty"):
        check_out(tmp_path / "empty")
