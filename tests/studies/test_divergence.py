"""studies/15_cross_cpu/divergence.py: arrays compared by name, masks by IoU, and the stage
probe's hashes stable between two runs on one machine."""

import numpy as np

from tests.helpers import study_module


def test_differing_arrays_and_the_worst_mask_iou():
    study = study_module("divergence")
    a = {"instance": np.zeros((1, 4, 4), np.uint8), "pose": np.eye(4)[None]}
    a["instance"][0, :2, :2] = 1
    b = {"instance": a["instance"].copy(), "pose": a["pose"].copy()}
    assert study.differing(a, b) == [] and study.mask_iou(a, b) == 1.0
    b["instance"][0, 2, 0] = 1  # one more pixel: IoU 4 / 5
    b["pose"][0, 0, 3] = 1e-9
    assert study.differing(a, b) == ["instance", "pose"]
    assert np.isclose(study.mask_iou(a, b), 0.8)


def test_the_stage_probe_is_the_same_twice_here():
    study = study_module("divergence")
    first = study.stage_hashes({})
    assert first == study.stage_hashes({})
    assert "settled poses (pybullet)" in first
