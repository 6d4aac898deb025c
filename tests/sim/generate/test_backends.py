"""The backends (sim/generate/backends/): a local pool and a local Ray cluster write the same
shard, byte for byte in its arrays, and report every frame."""

import h5py
import numpy as np
import pytest

from sim.dataset.shards import check_shard, shard_name
from sim.generate.backends.local import run_local
from sim.generate.backends.ray_backend import run_ray
from sim.generate.config import GenerateConfig


def config(out, backend="local") -> GenerateConfig:
    return GenerateConfig(objects=("drill",), frames=2, frames_per_shard=2, views_per_scene=2,
                          distractors=(1, 2), workers=1, out=str(out), backend=backend,
                          modalities=("depth", "instance", "points"))


def arrays(path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as h5:
        h5.visititems(lambda name, d: out.__setitem__(name, d[:])
                      if isinstance(d, h5py.Dataset) else None)
    return out


@pytest.fixture(scope="module")
def local_shard(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "d"
    out.mkdir()
    frames = []
    run_local(config(out), [0], frames.append)
    return out, frames


def test_local_pool_writes_the_shard_and_reports(local_shard):
    out, frames = local_shard
    assert sum(frames) == 2
    assert check_shard(out / shard_name(0), 2).ok


@pytest.mark.slow  # a Ray cluster's start-up (about a minute here); the default run keeps
# test_nothing_to_do_starts_no_cluster, the backend's path without a cluster
def test_ray_writes_the_same_shard(local_shard, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "d"
    out.mkdir()
    frames = []
    run_ray(config(out, "ray"), [0], frames.append)
    assert frames == [2]
    ours, theirs = arrays(local_shard[0] / shard_name(0)), arrays(out / shard_name(0))
    assert ours.keys() == theirs.keys()
    for name in ours:
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)


def test_nothing_to_do_starts_no_cluster(tmp_path):
    frames = []
    run_ray(config(tmp_path, "ray"), [], frames.append)
    assert frames == []
