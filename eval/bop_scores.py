"""Which cases of a test set one method got right by BOP's errors: estimates matched to the
cases as the BOP toolkit matches them, at every threshold (recalls and AR: eval/bop_summary.py).

The procedure of thodan/bop_toolkit's ``eval_calc_errors.py`` and ``eval_calc_scores.py``
(its ``scripts`` folder), ``bop_toolkit_lib/pose_matching.py`` and ``score.py``
(6D localisation, ``n_top = -1``), with the test set's cases as the targets:

- per image, the estimates of the test object, by decreasing score (ties in file order), the
  first k of them, k the image's number of cases;
- each estimate's errors against every case of its image (eval/bop_errors.py): MSSD (``inf``
  when the bounding spheres at the two poses do not overlap), MSPD times 640 / image width,
  VSD per tau (1 when the spheres' projections do not overlap);
- for every threshold (and tau), greedy matching in that order: an estimate takes the
  unmatched case of its image with the smallest error below the threshold;
- the recall of a set of cases (a bin, or all) at one threshold is the fraction matched, a
  case without an estimate a miss; AR_VSD, AR_MSSD, AR_MSPD are the means over the thresholds
  (VSD over 10 taus x 10 thresholds), AR their mean.

``assign`` gives each case one estimate for our rotation tables (Score, eval/results.py);
``estimates_of`` turns a method's pose per case into estimates (score 1, its prediction time
shared out over the images).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from eval import bop_errors as be
from eval.bop_model import BOPObject
from eval.bop_results import BOPEstimate
from eval.bop_summary import Correct
from eval.testsets import Case, TestSet
from learn.data import DataError

#: an image of a test set: (group, scene_id, im_id); group tells a sweep's levels apart
ImageKey = tuple[str, int, int]


def image_key(case: Case) -> ImageKey:
    if case.bop_id is None or case.K is None or case.size is None:
        raise DataError(f"case {case.frame_id}: no BOP image id or camera (BOP scores need "
                        "them)")
    return case.group, case.bop_id[0], case.bop_id[1]


def bop_object(test: TestSet) -> BOPObject:
    """The test object as BOP's errors see it; DataError when the test set has none."""
    if test.bop_object is None:
        raise DataError(f"{test.description}: no BOP model of the object (BOP scores and "
                        "results files need one)")
    return test.bop_object


def by_image(test: TestSet) -> dict[ImageKey, list[int]]:
    """Case indices by image, in case order."""
    images: dict[ImageKey, list[int]] = defaultdict(list)
    for i, case in enumerate(test.cases):
        images[image_key(case)].append(i)
    return dict(images)


def ranked(estimates: list[BOPEstimate], k: int) -> list[BOPEstimate]:
    """The first k estimates by decreasing score, ties in their given order."""
    return sorted(estimates, key=lambda e: e.score, reverse=True)[:k]


def match(errors: np.ndarray, threshold: float) -> list[int]:
    """``pose_matching.match_poses``: ``errors`` (E, G) of E ranked estimates against G
    targets; returns the target index each estimate matched (-1 none)."""
    taken: set[int] = set()
    out = []
    for row in errors:
        best, best_error = -1, threshold
        for g, e in enumerate(row):
            if g not in taken and e < best_error:
                best, best_error = g, e
        if best >= 0:
            taken.add(best)
        out.append(best)
    return out


def assign(test: TestSet, estimates: dict[ImageKey, list[BOPEstimate]]
           ) -> list[np.ndarray | None]:
    """One (4, 4) pose per case (None: a miss) for the rotation tables: in each image the
    ranked estimates take, in turn, the unassigned case whose true translation is nearest."""
    poses: list[np.ndarray | None] = [None] * len(test.cases)
    for key, cases in by_image(test).items():
        free = list(cases)
        for e in ranked(estimates.get(key, []), len(cases)):
            i = min(free, key=lambda c: be.te(e.t, test.cases[c].pose[:3, 3]))
            free.remove(i)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = e.R, e.t
            poses[i] = T
    return poses


def estimates_of(test: TestSet, poses: list[np.ndarray | None], seconds: float | None
                 ) -> dict[ImageKey, list[BOPEstimate]]:
    """A method's estimates by image from its (4, 4) pose per case (None: none), each of
    score 1 and time ``seconds`` over the images with a pose (-1 when None)."""
    obj_id = bop_object(test).obj_id
    produced = [(image_key(c), c, T) for c, T in zip(test.cases, poses) if T is not None]
    images = {key for key, _, _ in produced}
    per_image = -1.0 if seconds is None or not images else seconds / len(images)
    out: dict[ImageKey, list[BOPEstimate]] = {}
    for key, case, T in produced:
        out.setdefault(key, []).append(BOPEstimate(case.bop_id[0], case.bop_id[1], obj_id, 1.0,
                                                   T[:3, :3], T[:3, 3], per_image))
    return out


class DepthRenders:
    """z-depth (metres) of the test object rendered alone at a pose, one renderer per camera
    (our renderer: sim/render/renderer.py)."""

    def __init__(self, obj: BOPObject):
        self.obj = obj
        self._renderers: dict[tuple, tuple] = {}

    def depth(self, pose: np.ndarray, K: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """(H, W) float32 depth of the model at ``pose`` (4, 4, object to camera)."""
        from sim.core.camera import Intrinsics
        from sim.render.renderer import Renderer, to_render_mesh

        key = (*np.round(K, 6).ravel().tolist(), *size)
        if key not in self._renderers:
            renderer = Renderer(Intrinsics.from_matrix(K, *size))
            node = renderer.add(to_render_mesh(self.obj.mesh), np.eye(4))
            self._renderers[key] = (renderer, node)
        renderer, node = self._renderers[key]
        renderer.set_pose(node, pose)
        return renderer.instances(np.eye(4), [node])[1]

    def close(self) -> None:
        for renderer, _ in self._renderers.values():
            renderer.close()
        self._renderers.clear()


def _pose(e: BOPEstimate) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(e.R, float), np.asarray(e.t, float)


def correct(test: TestSet, estimates: dict[ImageKey, list[BOPEstimate]],
            renders: DepthRenders | None) -> Correct:
    """The matches of ``estimates`` (of the test object, by image) to the test set's cases
    (module docstring); VSD when ``renders`` is given."""
    obj = bop_object(test)
    n = len(test.cases)
    ok_mssd = np.zeros((n, len(be.MSSD_THRESHOLDS)), bool)
    ok_mspd = np.zeros((n, len(be.MSPD_THRESHOLDS)), bool)
    ok_vsd = np.zeros((n, len(be.VSD_TAUS), len(be.VSD_THRESHOLDS)), bool) if renders else None
    for key, cases in by_image(test).items():
        ests = ranked(estimates.get(key, []), len(cases))
        if not ests:
            continue
        gts = [test.cases[c] for c in cases]
        e_mssd = np.full((len(ests), len(gts)), math.inf)
        e_mspd = np.empty((len(ests), len(gts)))
        e_vsd = np.ones((len(ests), len(gts), len(be.VSD_TAUS)))
        depth_test, gt_depth = None, {}
        for a, est in enumerate(ests):
            R_e, t_e = _pose(est)
            for b, gt in enumerate(gts):
                R_g, t_g = gt.pose[:3, :3], gt.pose[:3, 3]
                if be.spheres_overlap(t_e, t_g, obj.diameter):
                    e_mssd[a, b] = be.mssd(R_e, t_e, R_g, t_g, obj.vertices, obj.symmetries)
                e_mspd[a, b] = be.mspd(R_e, t_e, R_g, t_g, gt.K, obj.vertices,
                                    obj.symmetries) * be.MSPD_WIDTH / gt.size[0]
                if renders is not None and be.sphere_projections_overlap(t_e, t_g,
                                                                      obj.diameter / 2):
                    depth_test = gt.ref.depth() if depth_test is None else depth_test
                    if b not in gt_depth:
                        gt_depth[b] = renders.depth(gt.pose, gt.K, gt.size)
                    est_depth = renders.depth(np.vstack([np.column_stack([R_e, t_e]),
                                                         [0, 0, 0, 1]]), gt.K, gt.size)
                    e_vsd[a, b] = be.vsd(depth_test, est_depth, gt_depth[b], gt.K, obj.diameter)
        e_mssd /= obj.diameter
        for k, th in enumerate(be.MSSD_THRESHOLDS):
            _mark(ok_mssd[:, k], cases, match(e_mssd, th))
        for k, th in enumerate(be.MSPD_THRESHOLDS):
            _mark(ok_mspd[:, k], cases, match(e_mspd, th))
        if ok_vsd is not None:
            for j in range(len(be.VSD_TAUS)):
                for k, th in enumerate(be.VSD_THRESHOLDS):
                    _mark(ok_vsd[:, j, k], cases, match(e_vsd[:, :, j], th))
    re = np.full(n, math.inf)
    t_err = np.full(n, math.inf)
    for i, T in enumerate(assign(test, estimates)):
        if T is not None:
            re[i] = be.re_deg(T[:3, :3], test.cases[i].pose[:3, :3])
            t_err[i] = be.te(T[:3, 3], test.cases[i].pose[:3, 3])
    return Correct(ok_mssd, ok_mspd, ok_vsd, re, t_err)


def _mark(column: np.ndarray, cases: list[int], matched: list[int]) -> None:
    for g in matched:
        if g >= 0:
            column[cases[g]] = True
