"""Estimates matched to cases as the BOP toolkit matches them: greedy by score, the smallest
error below each threshold; misses; MSPD scaled by the image width; VSD rendered."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from eval.bop_errors import symmetry_transformations
from eval.bop_model import BOPObject
from eval.bop_results import BOPEstimate
from eval.bop_scores import DepthRenders, assign, by_image, correct, estimates_of, match, ranked
from eval.testsets import Case, ShardFrameRef, TestSet
from learn.checkpoint import ObjectIdentity
from learn.data import DataError

NONE = {"kind": "none", "discrete": np.eye(3)[None].tolist(), "axis": None}
K = np.array([[500.0, 0, 80], [0, 500.0, 60], [0, 0, 1]])
BOX = trimesh.creation.box((0.1, 0.1, 0.1))


def flat_object() -> BOPObject:
    """Four vertices in the plane z = 0 (so a sideways shift d at depth z moves every
    projection by f d / z), diameter 0.1 m."""
    square = np.array([[-0.05, -0.05, 0], [0.05, -0.05, 0], [-0.05, 0.05, 0], [0.05, 0.05, 0]])
    return BOPObject(15, square, 0.1, symmetry_transformations({}), BOX)


def pose(x: float, y: float = 0.0, z: float = 1.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def cases_at(poses: list[tuple[int, np.ndarray]], width: int = 160,
             occlusion: list[float] | None = None) -> TestSet:
    """One case per (image id, true pose), every image of scene 0 and size (width, 120)."""
    cases, count = [], {}
    for k, (im, T) in enumerate(poses):
        gt_id = count.get(im, 0)
        count[im] = gt_id + 1
        cases.append(Case(ShardFrameRef(Path("none.h5"), im), 0.0 if occlusion is None
                          else occlusion[k], np.zeros((0, 3)), T[:3, 3], T, K=K,
                          size=(width, 120), bop_id=(0, im, gt_id)))
    identity = ObjectIdentity("035_power_drill", 15, "fixture", "h", NONE)
    return TestSet(cases, identity, np.zeros((1, 3)), {}, "fixture", flat_object())


def estimate(im: int, T: np.ndarray, score: float = 1.0) -> BOPEstimate:
    return BOPEstimate(0, im, 15, score, T[:3, :3], T[:3, 3])


def test_greedy_matching_takes_the_smallest_error_below_the_threshold():
    errors = np.array([[0.3, 0.1], [0.05, 0.2], [0.01, 0.02]])
    assert match(errors, 0.5) == [1, 0, -1]  # the third finds both taken
    assert match(errors, 0.08) == [-1, 0, 1]


def test_estimates_are_ranked_by_score_ties_in_order():
    a, b, c = (estimate(0, pose(0), s) for s in (0.5, 0.9, 0.5))
    assert ranked([a, b, c], 2) == [b, a]


def test_exact_estimates_are_right_at_every_threshold_and_a_missing_one_is_a_miss():
    test = cases_at([(0, pose(0.0)), (1, pose(0.1)), (2, pose(-0.1))])
    ests = {("", 0, 0): [estimate(0, pose(0.0))], ("", 0, 1): [estimate(1, pose(0.1))]}
    ok = correct(test, ests, None)
    assert ok.mssd[:2].all() and ok.mspd[:2].all() and ok.vsd is None
    assert not ok.mssd[2].any() and not ok.mspd[2].any()
    assert ok.re[:2] == pytest.approx(0, abs=1e-6) and np.isinf(ok.re[2])


def test_two_instances_in_one_image_are_matched_by_error_not_by_order():
    """Two instances of the object in one image; the higher-scored estimate is the second's
    pose: matching gives it to the second, the other to the first."""
    test = cases_at([(0, pose(-0.1)), (0, pose(0.1))])
    ests = {("", 0, 0): [estimate(0, pose(-0.1), 0.2), estimate(0, pose(0.1), 0.9)]}
    ok = correct(test, ests, None)
    assert ok.mssd.all()
    assert [T[0, 3] for T in assign(test, ests)] == [-0.1, 0.1]


def test_extra_estimates_beyond_the_instance_count_are_dropped():
    test = cases_at([(0, pose(0.0))])
    ests = {("", 0, 0): [estimate(0, pose(0.3), 0.9), estimate(0, pose(0.0), 0.1)]}
    assert not correct(test, ests, None).mssd.any()  # only the top one is considered


def test_mspd_is_scaled_by_640_over_the_image_width():
    """A shift of 0.024 m at 1 m with f = 500 moves every projection by 12 px: right for the
    thresholds 15..50 px at width 640 (8 of 10), and 10..50 at width 1280 (12 px there
    counts as 6)."""
    shifted = {("", 0, 0): [estimate(0, pose(0.024))]}
    for width, right in ((640, 8), (1280, 9)):
        ok = correct(cases_at([(0, pose(0.0))], width=width), shifted, None)
        assert int(ok.mspd.sum()) == right
    # MSSD: 0.024 / 0.1 = 0.24 of the diameter, right from 0.25 on: 6 of 10
    assert int(correct(cases_at([(0, pose(0.0))]), shifted, None).mssd.sum()) == 6


def test_far_off_estimates_fail_mssd_without_computing_it():
    ok = correct(cases_at([(0, pose(0.0))]), {("", 0, 0): [estimate(0, pose(0.2))]}, None)
    assert not ok.mssd.any()


def test_estimates_of_poses_share_the_time_over_the_images():
    test = cases_at([(0, pose(0.0)), (0, pose(0.1)), (1, pose(0.0))])
    est = estimates_of(test, [pose(0.0), None, pose(0.0)], seconds=3.0)
    assert sorted(est) == [("", 0, 0), ("", 0, 1)]
    assert all(e.time == 1.5 and e.obj_id == 15 and e.score == 1.0 for es in est.values()
               for e in es)
    assert by_image(test) == {("", 0, 0): [0, 1], ("", 0, 1): [2]}


def test_a_case_without_an_image_id_is_refused():
    test = cases_at([(0, pose(0.0))])
    test.cases[0].bop_id = None
    with pytest.raises(DataError, match="no BOP image id"):
        by_image(test)


def test_vsd_of_a_rendered_box_is_zero_at_the_truth_and_one_far_off():
    """The box rendered with our renderer: the scene's depth is the box at the true pose."""
    obj = BOPObject(15, np.asarray(BOX.vertices), 0.1732, symmetry_transformations({}), BOX)
    renders = DepthRenders(obj)
    try:
        truth = pose(0.0, 0.0, 0.6)
        scene = renders.depth(truth, K, (160, 120))
        assert scene.max() == pytest.approx(0.55, abs=1e-3) and (scene > 0).sum() > 100

        class Ref:
            def depth(self):
                return scene

        test = cases_at([(0, truth)])
        test.cases[0].ref = Ref()
        test = TestSet(test.cases, test.identity, test.model_points, {}, "box", obj)
        exact = correct(test, {("", 0, 0): [estimate(0, truth)]}, renders)
        assert exact.vsd.all()
        off = correct(test, {("", 0, 0): [estimate(0, pose(0.03, 0.0, 0.6))]}, renders)
        assert 0 < off.vsd.mean() < 1
    finally:
        renders.close()
