"""BOP's visibility test (bop19) and gt info, against values worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sim.annotate.occlusion import SilhouetteCounts
from sim.core.camera import Intrinsics
from sim.label.visibility import DELTA, distance_image, gt_info, visible_mask

CAMERA = Intrinsics(100.0, 200.0, 2.0, 1.0, 5, 3)


def test_distance_image_is_depth_times_the_ray_length():
    depth = np.full((3, 5), 2.0, np.float32)
    dist = distance_image(depth, CAMERA)
    assert dist.dtype == np.float32
    assert dist[1, 2] == pytest.approx(2.0)  # the principal point: distance = depth
    # pixel (u=4, v=0): ((4 - 2) / 100)^2 + ((0 - 1) / 200)^2 = 0.0004 + 0.000025
    assert dist[0, 4] == pytest.approx(2.0 * np.sqrt(1.000425), rel=1e-6)
    assert distance_image(np.zeros((3, 5)), CAMERA).max() == 0


def test_visible_where_real_depth_agrees_is_behind_or_missing():
    model = np.zeros((3, 5), np.float32)
    model[1, 1:5] = 1.0
    real = np.full((3, 5), 1.0, np.float32)
    real[1, 1] = 1.0 - 2 * DELTA  # an occluder 3 cm in front: not visible
    real[1, 2] = 1.0 - DELTA / 2  # 7.5 mm in front: within the tolerance
    real[1, 3] = 0.0  # no depth: visible in bop19
    real[1, 4] = 1.5  # real surface behind the model: visible (d_model - d_real < 0)
    visible = visible_mask(real, model, CAMERA)
    assert visible[1].tolist() == [False, False, True, True, True]
    assert not visible[0].any() and not visible[2].any()  # off the model


def test_gt_info_counts_and_boxes():
    model = np.zeros((3, 5), np.float32)
    model[0:2, 1:4] = 1.0  # 6 pixels in frame
    real = np.where(model > 0, 1.0, 0.0).astype(np.float32)
    real[0, 1] = 0.0  # one object pixel without depth
    visible = np.zeros((3, 5), bool)
    visible[1, 2:4] = True
    whole = SilhouetteCounts(np.array([6]), np.array([8]), np.array([[1, 0, 3, 2]]),
                             np.array([[1, -1, 3, 3]]))  # 2 more pixels above the image
    info = gt_info(real, model, whole, visible)
    assert (info.px_count_all, info.px_count_valid, info.px_count_visib) == (8, 5, 2)
    assert info.visib_fract == pytest.approx(2 / 8)
    assert info.bbox_obj == [1, -1, 2, 2]  # calc_2d_bbox: x_max - x_min, not the width
    assert info.bbox_visib == [2, 1, 1, 0]
    hidden = gt_info(real, model, whole, np.zeros((3, 5), bool))
    assert hidden.bbox_obj == hidden.bbox_visib == [-1, -1, -1, -1] and hidden.visib_fract == 0
