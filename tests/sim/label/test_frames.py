"""Reading real frames, their camera and their boxes; bad input named by flag and entry."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.label.frames import CameraFile, LabelError, read_boxes, read_frame
from tests.helpers import REAL_FRAMES


def test_a_real_frame_reads_in_metres():
    camera = CameraFile.read(REAL_FRAMES / "camera.json")
    assert camera.depth_scale == 0.1 and camera.intrinsics.fx == pytest.approx(1066.778)
    frame = read_frame(REAL_FRAMES, "000001", camera)
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.dtype == np.float32
    valid = frame.depth[frame.depth > 0]
    assert 0.5 < np.median(valid) < 1.5  # the README's 0.6 to 1.6 m
    assert 0.1 < (frame.depth == 0).mean() < 0.4  # a real sensor's holes


def test_boxes_read_in_order_and_bad_entries_are_named(tmp_path):
    camera = CameraFile.read(REAL_FRAMES / "camera.json").intrinsics
    boxes = read_boxes(REAL_FRAMES / "boxes.json", camera)
    assert list(boxes["000001"])[:2] == ["drill", "banana"]
    assert boxes["000003"]["soup_can"] == (176, 295, 280, 456)
    for bad in ([10, 10, 5, 20], [0, 0, 641, 20], [0, 0, 10], "0 0 10 10"):
        path = tmp_path / "boxes.json"
        path.write_text(json.dumps({"000001": {"drill": bad}}))
        with pytest.raises(LabelError, match=r"--boxes .*frame 000001 object drill: expected"):
            read_boxes(path, camera)
    with pytest.raises(LabelError, match="--boxes .*no such file"):
        read_boxes(tmp_path / "none.json", camera)


def test_a_missing_or_wrong_image_is_named(tmp_path):
    camera = CameraFile.read(REAL_FRAMES / "camera.json")
    with pytest.raises(LabelError, match="000009-color.png: expected an 8-bit colour PNG"):
        read_frame(REAL_FRAMES, "000009", camera)
    (tmp_path / "c.json").write_text("{}")
    with pytest.raises(LabelError, match=r"--camera .*c.json: expected a BOP camera.json"):
        CameraFile.read(tmp_path / "c.json")
