"""Segments read from the images (learn/data.py, with an image augmentation) back-project with
each frame's own camera: they lie on the stored points of the same segment for both cameras."""

import numpy as np
from scipy.spatial import cKDTree

from learn.data import Augment, SegmentOptions, ShardSegments


def test_image_segments_use_each_frames_camera(mixed):
    stored = ShardSegments(mixed, "drill", SegmentOptions(points=256, min_points=100))
    from_images = ShardSegments(mixed, "drill", SegmentOptions(points=256, min_points=100),
                                Augment(bleed=1e-9))  # reads the images; bleeds ~no points
    assert from_images.augment.needs_images and len(stored.items) >= 6
    rng = np.random.default_rng(0)
    for i, item in enumerate(stored.items):
        pts = from_images.read(i, rng)[0].numpy() + item.pose[:3, 3]  # back in the camera
        ref = stored.stored_points(i)  # back-projected at generation, up to 2,048 points
        assert np.median(cKDTree(ref).query(pts)[0]) < 0.002
