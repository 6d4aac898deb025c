"""A target's segment as training and testing cut it: visible points from a mask and depth, the
points a shard stores, sampling, the translation removed, masks eroded and dilated, bleed."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from learn.segments import (
    Augment,
    augmented_mask,
    centroid,
    finish,
    image_segment,
    sample_points,
    stored_points,
    visible_points,
)
from sim.dataset.instances import read_instances
from sim.dataset.shards import open_shard
from sim.formats.ycbv_reader import YCBVideo

K = np.array([[500.0, 0.0, 32.0], [0.0, 500.0, 24.0], [0.0, 0.0, 1.0]])


def square(size: int = 20, at: int = 10) -> np.ndarray:
    mask = np.zeros((48, 64), bool)
    mask[at:at + size, at:at + size] = True
    return mask


def test_visible_points_lie_on_the_object(ycbv_fixture, tmp_path, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path / "cache"))
    root, truth = ycbv_fixture
    frame = YCBVideo(root).read_frame("0060/000001")
    pts = visible_points(frame.label == 10, frame.depth, frame.K)
    assert pts.dtype == np.float32
    assert len(pts) == np.count_nonzero((frame.label == 10) & (frame.depth > 0)) > 100
    T = truth["poses"]["0060/000001"][10]
    obj = (pts - T[:3, 3]) @ T[:3, :3]  # into the model frame
    from sim.assets import builtin_asset

    surface = builtin_asset("011_banana").model_points
    assert np.median(cKDTree(surface).query(obj)[0]) < 0.004


def test_pixels_without_depth_are_not_points():
    depth = np.full((48, 64), 0.5, np.float32)
    depth[10:15] = 0.0  # 5 of the square's 20 rows have no depth
    pts = visible_points(square(), depth, K)
    assert len(pts) == 15 * 20 and np.all(pts[:, 2] == np.float32(0.5))


def test_stored_points_are_the_shards_ragged_rows(reference):
    with open_shard(reference / "shard-00000.h5") as h5:
        t = read_instances(h5, ("points_offsets", "is_target"))
        everything = h5["instances/points"][:]
        sizes = []
        for r in range(len(t["is_target"])):
            a, b = t["points_offsets"][r:r + 2]
            got = stored_points(h5["instances/points"], t["points_offsets"], r)
            np.testing.assert_array_equal(got, everything[a:b])
            sizes.append(len(got))
    assert sum(sizes) == len(everything) and 0 in sizes and max(sizes) > 0  # others store none


def test_sampling_and_the_translation_removed():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(10, 3)) + [0.0, 0.0, 1.0]
    assert sample_points(points, 4, rng).shape == (4, 3)
    assert len(np.unique(sample_points(points, 10, np.random.default_rng(1)), axis=0)) == 10
    assert sample_points(points, 30, rng).shape == (30, 3)  # with replacement only when short
    np.testing.assert_allclose(centroid(points), points.mean(axis=0))
    assert centroid(np.zeros((0, 3))) is None
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix()
    pose[:3, 3] = [0.1, 0.2, 1.0]
    x, label = finish(points, pose, 64, "gt", Augment(), np.random.default_rng(2))
    assert x.shape == (64, 3) and np.allclose(label.numpy(), [0.0, 0.3, 0.0], atol=1e-6)
    assert np.all(np.isin(np.round(x.numpy() + pose[:3, 3], 5),
                          np.round(points, 5)).all(axis=1))
    x, _ = finish(points, pose, 1000, "centroid", Augment(), np.random.default_rng(2))
    assert abs(x.numpy().mean(axis=0)).max() < 0.1  # about the centroid
    shifted, _ = finish(points, pose, 1000, "centroid", Augment(centroid_sigma=0.05),
                        np.random.default_rng(2))
    assert not np.allclose(shifted, x)


def test_masks_are_eroded_or_dilated_and_bleed_takes_points_around():
    mask = square()
    sizes = {int(augmented_mask(mask, Augment(mask_px=3), np.random.default_rng(s)).sum())
             for s in range(20)}
    assert min(sizes) < mask.sum() < max(sizes)
    assert augmented_mask(square(size=2), Augment(mask_px=5), np.random.default_rng(0)).any()
    depth = np.where(mask, 0.5, 0.8).astype(np.float32)  # the object before a wall
    pts = image_segment(mask, depth, K, Augment(bleed=0.5), np.random.default_rng(0), 100)
    assert len(pts) == 100 and 20 < np.count_nonzero(pts[:, 2] > 0.6) < 80
    plain = image_segment(mask, depth, K, Augment(), np.random.default_rng(0), 100)
    assert len(plain) == mask.sum() and np.all(plain[:, 2] == np.float32(0.5))


@pytest.mark.parametrize("radius", [1, 4])
def test_a_dilated_mask_holds_the_mask(radius):
    mask = square()
    for seed in range(10):
        out = augmented_mask(mask, Augment(mask_px=radius), np.random.default_rng(seed))
        assert np.all(out[mask]) or np.all(mask[out])  # grown around it, or shrunk inside it
