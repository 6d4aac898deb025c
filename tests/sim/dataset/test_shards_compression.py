"""Image codecs of the shards (--compression): same decoded data, same config hash, and the
default opens in plain h5py without plugins (the contract, docs/format.md)."""

from __future__ import annotations

import json
import subprocess
import sys
import zlib

import h5py
import numpy as np
import pytest

from sim.core.errors import ConfigError
from sim.dataset.shards import ShardWriter, chunk_encoder, image_compression, write_image
from sim.generate.config import GenerateConfig
from tests.conftest import generate
from tests.sim.generate.test_driver import arrays, assert_same


def test_lzf_shards_decode_to_the_default_arrays_under_the_same_hash(reference, tmp_path):
    out = tmp_path / "gzip"
    assert generate(out, "--compression", "lzf") == 0
    assert_same(arrays(reference), arrays(out))
    manifests = [json.loads((d / "manifest.json").read_text()) for d in (reference, out)]
    assert manifests[0]["config_hash"] == manifests[1]["config_hash"]
    assert [m["compression"] for m in manifests] == ["gzip", "lzf"]
    for folder, codec in ((reference, "gzip"), (out, "lzf")):
        with h5py.File(folder / "shard-00000.h5", "r") as h5:
            assert {h5[m].compression for m in ("rgb", "depth", "instance")} == {codec}
            assert h5["depth"].shuffle


def test_plain_h5py_reads_the_default_codec_without_plugins(reference):
    """A fresh interpreter that imports only h5py and numpy decodes the default shards."""
    shard = reference / "shard-00000.h5"
    code = ("import sys, h5py\n"
            f"h5 = h5py.File({str(shard)!r}, 'r')\n"
            "print(int(h5['depth'][()].astype('int64').sum()), int(h5['rgb'][()].sum()))\n"
            "assert 'hdf5plugin' not in sys.modules\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    with h5py.File(shard, "r") as h5:
        expected = [int(h5["depth"][()].astype(np.int64).sum()), int(h5["rgb"][()].sum())]
    assert [int(x) for x in done.stdout.split()] == expected
    assert expected[0] > 0


def test_zstd_shard_round_trips_through_hdf5plugin(tmp_path):
    hdf5plugin = pytest.importorskip("hdf5plugin")
    rng = np.random.default_rng(0)
    depth = rng.integers(0, 20000, (2, 48, 64), dtype=np.uint16)
    writer = ShardWriter(tmp_path / "shard-00000.h5", 2, {"schema": "rotsim.shard/1"}, (48, 64),
                         ("depth",), "zstd")
    for i in range(2):
        writer.write_frame(i, "ycbv1", np.eye(3), {"depth": depth[i]},
                           {"instance_id": np.array([1], np.int32)})
    writer.commit({})
    with h5py.File(tmp_path / "shard-00000.h5", "r") as h5:
        plist = h5["depth"].id.get_create_plist()
        assert hdf5plugin.ZSTD_ID in [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
        np.testing.assert_array_equal(h5["depth"][()], depth)


def test_compression_is_validated_and_left_out_of_the_hash():
    with pytest.raises(ConfigError, match="--compression"):
        GenerateConfig(compression="bzip2")
    assert GenerateConfig(compression="lzf").hash() == GenerateConfig().hash()


@pytest.mark.parametrize("codec", ["gzip", "lzf"])
def test_image_chunks_decode_as_hdf5s_filters_read_them(tmp_path, codec):
    """The writer encodes gzip chunks itself (HDF5's byte shuffle, then ISA-L's deflate): each
    chunk is a zlib stream of the shuffled frame (undone here with zlib and numpy), and HDF5's
    own filters read the frames back, as they read h5py's own write; other codecs go through
    h5py, byte for byte its write."""
    rng = np.random.default_rng(0)
    frames = {"rgb": rng.integers(0, 4, (3, 48, 64, 3)).astype(np.uint8),
              "depth": (rng.integers(6000, 6100, (3, 48, 64)) * (rng.random((3, 48, 64)) < 0.8)
                        ).astype(np.uint16),
              "instance": rng.integers(0, 3, (3, 48, 64)).astype(np.uint8)}
    ours = ShardWriter(tmp_path / "shard-00000.h5", 3, {}, (48, 64), tuple(frames), codec)
    for i in range(3):
        ours.write_frame(i, "ycbv1", np.eye(3), {k: v[i] for k, v in frames.items()},
                         {"instance_id": np.arange(1, 3, dtype=np.int32)})
    ours.commit({})
    with h5py.File(tmp_path / "shard-00000.h5", "r") as h5, \
            h5py.File(tmp_path / "theirs.h5", "w") as theirs:
        for name, data in frames.items():
            ds = theirs.create_dataset(name, data.shape, data.dtype, chunks=(1, *data.shape[1:]),
                                       **image_compression(codec))
            for i in range(3):
                ds[i] = data[i]
            assert (chunk_encoder(ds) is None) == (codec != "gzip")
            np.testing.assert_array_equal(h5[name][()], data)  # HDF5's filters decode it
            for i in range(3):
                offset = (i,) + (0,) * (data.ndim - 1)
                chunk = h5[name].id.read_direct_chunk(offset)[1]
                if codec == "lzf":
                    assert chunk == ds.id.read_direct_chunk(offset)[1]
                    continue
                raw = np.frombuffer(zlib.decompress(chunk), np.uint8)
                size = data.dtype.itemsize  # HDF5's shuffle: byte k of every element first
                frame = raw.reshape(size, -1).T.copy().view(data.dtype).reshape(data.shape[1:])
                np.testing.assert_array_equal(frame, data[i])


def test_an_image_of_another_shape_or_dtype_is_written_as_h5py_writes_it(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as h5:
        ds = h5.create_dataset("depth", (2, 4, 5), np.uint16, chunks=(1, 4, 5),
                               **image_compression("gzip"))
        encoder = chunk_encoder(ds)
        write_image(ds, 0, np.full((4, 5), 7.0), encoder)  # float: converted by h5py
        write_image(ds, 1, np.arange(5, dtype=np.uint16), encoder)  # broadcast by h5py
        np.testing.assert_array_equal(ds[0], np.full((4, 5), 7))
        np.testing.assert_array_equal(ds[1], np.tile(np.arange(5), (4, 1)))
