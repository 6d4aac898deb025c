"""Both versions of the shard contract (sim/dataset/shards.py): version 2 records each frame's
camera; a version 1 shard (one K in its attributes) still reads, every frame with that K."""

import shutil

import h5py
import numpy as np

from sim.core.camera import Intrinsics
from sim.dataset.shards import frame_cameras, frame_intrinsics, frame_K, open_shard


def test_version_2_records_each_frames_camera(mixed):
    with open_shard(mixed / "shard-00000.h5") as h5:
        Ks, names = frame_intrinsics(h5), frame_cameras(h5)
        assert Ks.shape == (6, 3, 3) and len(names) == 6
        for f, name in enumerate(names):
            expected = Intrinsics.ycbv(1 if name == "ycbv1" else 2).K
            np.testing.assert_array_equal(Ks[f], expected)
            np.testing.assert_array_equal(frame_K(h5, f), expected)


def test_a_version_1_shard_reads_with_its_one_camera(reference, tmp_path):
    old = tmp_path / "shard-00000.h5"
    shutil.copy(reference / "shard-00000.h5", old)
    K2 = Intrinsics.ycbv(2).K
    with h5py.File(old, "r+") as h5:  # what version 1 wrote: no per-frame camera
        del h5["K"], h5["camera"]
        h5.attrs["schema"] = "rotsim.shard/1"
        h5.attrs["K"] = K2
    with open_shard(old) as h5:
        Ks = frame_intrinsics(h5)
        assert Ks.shape == (3, 3, 3) and np.array_equal(Ks, np.stack([K2] * 3))
        np.testing.assert_array_equal(frame_K(h5, 2), K2)
        assert frame_cameras(h5) == ["ycbv2"] * 3
