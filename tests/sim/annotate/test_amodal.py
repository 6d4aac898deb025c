"""The amodal modality: COCO run lengths, each instance's full in-frame silhouette."""

from __future__ import annotations

import numpy as np
import pytest

from sim.annotate.amodal import decode_rle, encode_rle
from sim.dataset.shards import open_shard
from tests.conftest import generate


def coco_decode(counts, h, w) -> np.ndarray:
    """COCO's uncompressed RLE decoded by walking the runs (column-major, zeros first)."""
    flat, value = [], 0
    for c in counts:
        flat += [value] * int(c)
        value = 1 - value
    return np.array(flat, bool).reshape(w, h).T


def test_rle_worked_by_hand():
    mask = np.array([[0, 1, 0], [1, 1, 0]], bool)  # columns: (0, 1), (1, 1), (0, 0)
    assert encode_rle(mask).tolist() == [1, 3, 2]
    assert encode_rle(np.ones((2, 2), bool)).tolist() == [0, 4]  # starts with a zero run
    np.testing.assert_array_equal(decode_rle([1, 3, 2], (2, 3)), mask)


def test_rle_round_trip_on_random_masks():
    rng = np.random.default_rng(0)
    for shape in ((1, 1), (5, 7), (48, 64)):
        mask = rng.random(shape) < 0.3
        counts = encode_rle(mask)
        assert counts.sum() == mask.size
        np.testing.assert_array_equal(coco_decode(counts, *shape), mask)
        np.testing.assert_array_equal(decode_rle(counts, shape), mask)
    with pytest.raises(ValueError, match="expected 2 x 3"):
        decode_rle([1, 2], (2, 3))


def test_generated_amodal_masks_are_the_full_silhouettes(tmp_path):
    out = tmp_path / "ds"
    assert generate(out, "--modalities", "depth,instance,amodal") == 0
    for shard in sorted(out.glob("shard-*.h5")):
        with open_shard(shard) as h5:
            t = {k: h5["instances"][k][:] for k in h5["instances"]}
            instance = h5["instance"][:]
            assert "rgb" not in h5 and "points" not in t
        off = t["amodal_offsets"]
        assert len(off) == len(t["frame"]) + 1
        for r in range(len(t["frame"])):
            mask = coco_decode(t["amodal_rle"][off[r]:off[r + 1]], 480, 640)
            assert np.count_nonzero(mask) == t["full_px"][r]
            visible = instance[t["frame"][r]] == t["instance_id"][r]
            assert not np.any(visible & ~mask)  # the visible part lies inside the silhouette
            if t["full_px"][r]:
                ys, xs = np.nonzero(mask)
                assert t["bbox_full"][r].tolist() == [xs.min(), ys.min(), np.ptp(xs) + 1,
                                                      np.ptp(ys) + 1]
        assert np.any(t["full_px"] > t["visible_px"])  # some occlusion to see
