"""learn.data on a real generated dataset and on the YCB-Video fixture; the global sampler."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from learn.data import (
    Augment,
    DataError,
    SegmentOptions,
    ShardSegments,
    YCBVSegments,
    split_by_group,
)
from learn.distributed import GlobalBatchSampler, World
from sim.dataset.shards import open_shard


def stored_segment(root, source: str, pose: np.ndarray) -> np.ndarray:
    """The stored points of a target (camera frame) from its shard, via an independent read."""
    name, frame = source.split(":")
    with open_shard(root / name) as h5:
        t = h5["instances"]
        row = np.flatnonzero((t["frame"][:] == int(frame)) & t["is_target"][:])[0]
        a, b = t["points_offsets"][row:row + 2]
        np.testing.assert_allclose(t["pose"][row], pose, atol=1e-6)
        return t["points"][a:b]


def test_items_are_segment_points_minus_translation_with_axis_angle_label(drill80):
    ds = ShardSegments(drill80, "drill")
    assert len(ds) >= 64
    for index in (0, len(ds) // 2, len(ds) - 1):
        points, label, meta = ds[index]
        assert points.shape == (256, 3) and points.dtype == torch.float32
        pose = ds.items[index].pose
        np.testing.assert_allclose(Rotation.from_rotvec(label.numpy()).as_matrix(), pose[:3, :3],
                                   atol=1e-5)
        segment = stored_segment(drill80, meta["source"], pose)
        dist, _ = cKDTree(segment).query(points.numpy() + pose[:3, 3])
        assert dist.max() < 1e-6  # every point is a stored point, shifted by the translation


def test_sampling_is_seeded_by_epoch_and_index(drill80):
    ds = ShardSegments(drill80, "drill")
    a, b, c = ds[(3, 5)][0], ds[(3, 5)][0], ds[(4, 5)][0]
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert torch.equal(ds[5][0], ds[(0, 5)][0])


def test_filters_and_centroid_translation(drill80):
    ds = ShardSegments(drill80, "drill", SegmentOptions(occlusion=(0.0, 0.3), min_points=200))
    assert all(item.occlusion <= 0.3 for item in ds.items)
    full = ShardSegments(drill80, "drill")
    assert len(ds) < len(full)
    centred = ShardSegments(drill80, "drill", SegmentOptions(translation="centroid", points=4096))
    # with many samples the sampled points' mean is close to the segment centroid, i.e. 0
    assert centred[0][0].mean(0).abs().max() < 0.01
    with pytest.raises(DataError, match="--data .*no segments of 035_power_drill"):
        ShardSegments(drill80, "drill", SegmentOptions(min_points=10**7))
    with pytest.raises(DataError, match="no manifest.json"):
        ShardSegments(drill80 / "nowhere", "drill")


def test_augmentations_change_points_deterministically(drill80):
    plain = ShardSegments(drill80, "drill")
    bleed = ShardSegments(drill80, "drill", augment=Augment(bleed=0.3))
    mask = ShardSegments(drill80, "drill", augment=Augment(mask_px=3))
    shifted = ShardSegments(drill80, "drill", augment=Augment(centroid_sigma=0.01))
    index = 0
    pose = plain.items[index].pose
    segment = stored_segment(drill80, plain[index][2]["source"], pose)
    tree = cKDTree(segment)
    far = tree.query(bleed[index][0].numpy() + pose[:3, 3])[0] > 0.003
    assert 0.1 < far.mean() < 0.5  # about 30% of the points come from around the mask
    assert torch.equal(bleed[index][0], bleed[index][0])
    assert not torch.equal(mask[(0, 1)][0], plain[(0, 1)][0])
    offset = (shifted[index][0] - plain[index][0]).numpy()
    np.testing.assert_allclose(offset, offset[:1].repeat(256, 0), atol=1e-6)  # one shift
    assert 0 < np.abs(offset[0]).max() < 0.06


def test_split_by_group_is_disjoint_and_complete():
    train, val = split_by_group(list(range(10)) * 3, 0.2, seed=1)
    assert set(train) | set(val) == set(range(10)) and not set(train) & set(val)
    assert len(val) == 2
    assert split_by_group([0], 0.5, 0) == ([0], [])


def test_global_batches_split_disjointly_over_ranks():
    one = GlobalBatchSampler(50, 8, seed=3)
    ranks = [GlobalBatchSampler(50, 8, seed=3, world=World(r, 2)) for r in range(2)]
    for s in (one, *ranks):
        s.set_epoch(2)
    for whole, a, b in zip(one, *ranks):
        assert sorted(whole) == sorted(a + b) and not set(a) & set(b)
    assert len(one) == len(ranks[0]) == 6  # 50 // 8, the incomplete batch dropped
    with pytest.raises(ValueError, match="--batch-size 7"):
        GlobalBatchSampler(50, 7, 0, World(0, 2))


def test_ycbv_segments_read_the_fixture(ycbv_fixture):
    root, truth = ycbv_fixture
    ids = ["0048/000001", "0048/000002", "0060/000001"]
    ds = YCBVSegments(root, "drill", ids)
    assert ds.items == ["0048/000001", "0048/000002"] and ds.skipped == 1
    for i, fid in enumerate(ds.items):
        _, label, meta = ds[i]
        assert meta["source"] == fid
        np.testing.assert_allclose(Rotation.from_rotvec(label.numpy()).as_matrix(),
                                   truth["poses"][fid][15][:3, :3], atol=1e-5)
    with pytest.raises(DataError, match="--object tuna"):
        YCBVSegments(root, "tuna", ids)


def ycbv_copy_with_small_segments(ycbv_fixture, tmp_path):
    """A copy of the fixture root plus two drill frames in YCB-Video's exact format: 0048/000003
    lists the drill in its meta but its label has no drill pixel; 0048/000004 keeps 10."""
    import shutil

    import cv2

    src, _ = ycbv_fixture
    root = tmp_path / "YCB_Video_Dataset"
    shutil.copytree(src, root)
    seq = root / "data" / "0048"
    for frame, keep in (("000003", 0), ("000004", 10)):
        for suffix in ("-color.png", "-depth.png", "-meta.mat"):
            shutil.copy(seq / f"000002{suffix}", seq / f"{frame}{suffix}")
        label = cv2.imread(str(seq / "000002-label.png"), cv2.IMREAD_UNCHANGED)
        rows, cols = np.nonzero(label == 15)
        label[rows[keep:], cols[keep:]] = 0
        cv2.imwrite(str(seq / f"{frame}-label.png"), label)
    return root


def test_ycbv_segments_drop_small_and_empty_segments(ycbv_fixture, tmp_path, monkeypatch):
    import cv2

    from sim.formats.ycbv_occlusion import cache_path

    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root = ycbv_copy_with_small_segments(ycbv_fixture, tmp_path)
    ids = ["0048/000001", "0048/000002", "0048/000003", "0048/000004"]
    ds = YCBVSegments(root, "drill", ids)  # default --min-points 32
    assert ds.items == ["0048/000001", "0048/000002"]
    assert ds.dropped == {"fewer than 32 points": 2, "occlusion outside [0.0, 1.0]": 0}
    few = YCBVSegments(root, "drill", ids, SegmentOptions(min_points=1))
    assert few.items == ["0048/000001", "0048/000002", "0048/000004"]
    points, _, meta = few[2]
    assert meta["source"] == "0048/000004"
    assert len(np.unique(points.numpy(), axis=0)) == 10  # its 10 points, nothing invented
    # --min-points 0 still never yields an empty segment
    assert "0048/000003" not in YCBVSegments(root, "drill", ids, SegmentOptions(min_points=0)).items
    # the counts are cached beside the occlusion cache, and agree with the PNGs
    cached = json.loads((cache_path(root).with_name("segment_px.json")).read_text())
    for fid in ids:
        label = cv2.imread(str(root / "data" / f"{fid}-label.png"), cv2.IMREAD_UNCHANGED)
        depth = cv2.imread(str(root / "data" / f"{fid}-depth.png"), cv2.IMREAD_UNCHANGED)
        assert cached[fid]["15"] == np.count_nonzero((label == 15) & (depth > 0))
    with pytest.raises(DataError, match=r"no segment of 035_power_drill with at least 32 points"):
        YCBVSegments(root, "drill", ["0048/000003", "0048/000004"])


def test_ycbv_segments_filter_by_occlusion(ycbv_fixture, tmp_path, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, truth = ycbv_fixture
    assert 0.3 < truth["drill_occlusion"] < 0.7  # half the drill's pixels were cleared
    ids = ["0048/000001", "0048/000002"]
    low = YCBVSegments(root, "drill", ids, SegmentOptions(occlusion=(0.0, 0.2)))
    assert low.items == ["0048/000002"]
    assert low.dropped["occlusion outside [0.0, 0.2]"] == 1
    high = YCBVSegments(root, "drill", ids, SegmentOptions(occlusion=(0.3, 1.0)))
    assert high.items == ["0048/000001"]


def test_symmetric_loss_needs_a_symmetric_object(ycbv_fixture, tmp_path, capsys):
    from learn.cli import main as train_main

    root, _ = ycbv_fixture
    args = ["--ycbv", str(root), "--with-syn", "--batch-size", "1", "--points", "32",
            "--width", "0.25", "--val-fraction", "0", "--epochs", "1", "--workers", "0",
            "--min-points", "1", "--loss", "symmetric"]
    assert train_main([*args, "--object", "banana", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--loss symmetric" in err and "011_banana" in err
    assert not (tmp_path / "b" / "last.pt").exists()
    # the cracker box has the YCB-Video box symmetry, checked against the fixture's mesh
    assert YCBVSegments(root, "cracker_box", ["0060/000001"]).identity().symmetry[
        "kind"] == "discrete"
