"""The one reader of the instance table (sim/dataset/instances.py), on a real generated
dataset and checked against h5py directly."""

import h5py
import numpy as np
import pytest

from sim.dataset.instances import OCCLUDERS, frame_occluders, read_instances, target_occlusion
from sim.dataset.shards import open_shard


def test_read_instances_matches_h5py(reference):
    path = reference / "shard-00000.h5"
    with open_shard(path) as h5:
        table = read_instances(h5)
        some = read_instances(h5, ("occlusion", "frame"))
        with pytest.raises(KeyError):
            read_instances(h5, ("no_such_column",))
    with h5py.File(path, "r") as raw:
        names = set(raw["instances"]) - {"points"}
        assert set(table) == names
        for name in names:
            np.testing.assert_array_equal(table[name], raw["instances"][name][:])
    assert list(some) == ["occlusion", "frame"]


def test_target_occlusion_is_every_target_row(reference):
    expected = []
    for path in sorted(reference.glob("shard-*.h5")):
        with h5py.File(path, "r") as raw:
            t = raw["instances"]
            expected += t["occlusion"][:][t["is_target"][:]].tolist()
    o, modes = target_occlusion(reference, with_occluders=True)
    assert o.tolist() == pytest.approx(expected)
    assert len(modes) == len(o) and set(modes) <= {"", *OCCLUDERS}


def test_frame_occluders_by_hand():
    table = {"frame": np.array([0, 0, 1, 1, 2]),
             "placed_occluder": np.array([False, True, False, True, False]),
             "floating_occluder": np.array([True, True, False, False, False])}
    assert frame_occluders(table) == {0: "floating", 1: "resting", 2: "none"}
    assert frame_occluders({"frame": np.array([0])}) == {}
