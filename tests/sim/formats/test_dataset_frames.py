"""The exporters' view of a dataset (sim/formats/dataset_frames.py): every frame with its own
instance rows, checked against h5py; YCB-Video's camera recognised from K."""

import h5py
import numpy as np
import pytest

from sim.core.camera import YCBV_CAMERA_1, YCBV_CAMERA_2
from sim.core.errors import ExportError
from sim.formats.dataset_frames import Dataset, export_models, ycbv_camera


def K_of(fx, fy, cx, cy) -> np.ndarray:
    return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])


def test_ycbv_camera_by_intrinsics_and_size():
    assert ycbv_camera(K_of(*YCBV_CAMERA_1), 640, 480) == 1
    assert ycbv_camera(K_of(*YCBV_CAMERA_2), 640, 480) == 2
    assert ycbv_camera(K_of(*YCBV_CAMERA_1), 1280, 960) is None
    fx, fy, cx, cy = YCBV_CAMERA_1
    assert ycbv_camera(K_of(fx, fy, cx + 0.01, cy), 640, 480) is None


def test_frames_carry_their_own_rows(reference):
    data = Dataset(reference)
    frames = list(data.frames())
    assert len(frames) == sum(s.frames for s in data.shards) == 6
    for frame in frames:
        with h5py.File(frame.shard.path, "r") as raw:
            expected = np.flatnonzero(raw["instances/frame"][:] == frame.index)
        np.testing.assert_array_equal(frame.rows, expected)
        assert frame.shard.depth_scale == pytest.approx(1e-4)
    assert set(data.classes) >= {15}  # the drill's class
    names = [a.name for a in export_models(data.catalog(), data.classes)]
    assert "035_power_drill" in names and len(names) == len(set(names))


def test_not_a_dataset(tmp_path):
    with pytest.raises(ExportError, match="no manifest.json"):
        Dataset(tmp_path)
