"""Cameras by name or file (sim/core/camera.py): YCB-Video's two, a BOP camera.json, a small
YAML, and the one-line errors; the generator's config hashes a file camera by its content."""

import json

import pytest

from sim.core.camera import Intrinsics, camera_choices, read_camera_file
from sim.core.errors import ConfigError
from sim.generate.config import GenerateConfig


def test_named_cameras():
    assert camera_choices("ycbv1") == {"ycbv1": Intrinsics.ycbv(1)}
    assert camera_choices("ycbv") == {"ycbv1": Intrinsics.ycbv(1), "ycbv2": Intrinsics.ycbv(2)}
    assert Intrinsics.ycbv(2).cy - Intrinsics.ycbv(1).cy == pytest.approx(38.3812)


def test_bop_camera_json_and_yaml(tmp_path):
    bop = tmp_path / "camera.json"  # as BOP datasets ship it (ycbv's camera_uw.json values)
    bop.write_text(json.dumps({"cx": 312.9869, "cy": 241.3109, "depth_scale": 0.1,
                               "fx": 1066.778, "fy": 1067.487, "height": 480, "width": 640}))
    assert read_camera_file(bop) == Intrinsics.ycbv(1)
    small = tmp_path / "cam.yaml"
    small.write_text("fx: 600\nfy: 601\ncx: 319.5\ncy: 239.5\nwidth: 640\nheight: 480\n")
    assert camera_choices(str(small)) == {"file": Intrinsics(600, 601, 319.5, 239.5, 640, 480)}


def test_bad_cameras_are_named(tmp_path):
    with pytest.raises(ConfigError, match="^--camera ycbv3: expected ycbv1, ycbv2, ycbv or a"):
        camera_choices("ycbv3")
    partial = tmp_path / "cam.json"
    partial.write_text('{"fx": 600, "fy": 600}')
    with pytest.raises(ConfigError, match="missing cx, cy, width, height"):
        read_camera_file(partial)
    partial.write_text('{"fx": 0, "fy": 600, "cx": 1, "cy": 1, "width": 64, "height": 48}')
    with pytest.raises(ConfigError, match="must be positive"):
        read_camera_file(partial)
    with pytest.raises(ConfigError, match="--camera"):
        GenerateConfig(objects=("drill",), camera="nothing")


def test_config_hash_keeps_old_datasets_and_counts_a_file_by_content(tmp_path):
    old = GenerateConfig(objects=("drill",))
    assert GenerateConfig(objects=("drill",), camera="ycbv1").hash() == old.hash()
    assert "camera" not in old.data_config()  # as before --camera existed
    assert GenerateConfig(objects=("drill",), camera="ycbv").hash() != old.hash()
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    for path in (a, b):
        path.write_text("fx: 600\nfy: 600\ncx: 320\ncy: 240\nwidth: 640\nheight: 480\n")
    ha = GenerateConfig(objects=("drill",), camera=str(a)).hash()
    assert ha == GenerateConfig(objects=("drill",), camera=str(b)).hash() != old.hash()
