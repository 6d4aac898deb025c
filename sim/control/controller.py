"""Occlusion as a control input: views whose target occlusion factor O falls in a band.

Per frame, a closed loop:

1. Sample a view of a target. When an occluder may be needed, every other view is low (at
   most 35 degrees above the support): a resting object cannot hide a target seen from above.
2. Measure the natural O of every target (one instance pass and their silhouettes). In the
   band: done. Above it: another view.
3. Below it: place an occluder, a catalogue object not in the scene, for this view only (the
   settled scene that other views share is not touched):
   - resting: in one of its stable poses (trimesh) on the support, between the target and the
     camera, slid across the line of sight by an offset s;
   - floating (``--occluder floating``, or the fallback of ``auto`` after ``RESTING_FIRST``
     views: bins, whose walls and clutter leave little room): at a depth between camera and
     target, slid across the line of sight in the image plane.
   O(s) falls from O(0), the occluder centred on the line of sight, towards the natural O as
   s grows: regula falsi on s finds a placement in the band, aiming at its level. Each step is
   one instance pass, rasterised and read back only in the box of the targets' full
   silhouettes (the exact pixel counts at a fraction of the cost). Candidates whose projected
   hull cannot cover enough of the target's visible pixels are skipped without rendering; a
   placement that interpenetrates the scene (pybullet) or does not stand on the support is
   rejected.
4. At most ``MAX_VIEWS`` views; when none reaches the band the frame keeps the closest one
   (the generator then settles a new scene: the target may be buried in this one).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, assert_never

import cv2
import numpy as np

from sim.annotate.occlusion import occlusion_factor, union_box
from sim.annotate.views import SceneViews, View
from sim.assets import Asset, Catalog
from sim.assets.extent import footprint_within, hull_vertices, radius
from sim.control.placement import OccluderLine, floating_line, resting_line
from sim.control.request import OcclusionRequest, Placement
from sim.control.rootfind import regula_falsi
from sim.core.bins import OcclusionVariant
from sim.core.camera import Intrinsics, ViewSampler
from sim.core.geometry import transform_points
from sim.scene.clutter import Scene
from sim.scene.physics import Physics

MAX_VIEWS = 24  # views tried per frame
#: occluders (object, resting pose, distance) tried per view and placement; a resting try
#: that cannot reach the band costs one instance pass
OCCLUDERS_PER_VIEW: dict[Placement, int] = {"resting": 6, "floating": 3}
#: placements (resting pose, yaw, distance; or orientation) drawn per occluder, of which the
#: one whose projected hull covers most of the target is solved for (no render to choose)
CANDIDATES: dict[Placement, int] = {"resting": 8, "floating": 1}
SOLVER_STEPS = 12
LOW_VIEWS = ViewSampler(elevation=(5.0, 35.0))


class PlacedOccluder(NamedTuple):
    """An occluder added for one view: the asset at a (4, 4) object-to-world pose."""

    asset: Asset
    pose: np.ndarray
    placement: Placement


@dataclass(frozen=True)
class ControlRecord:
    """How a frame's occlusion was reached: views tried, whether every target is in the band,
    and the occluder added (None: no occluder)."""

    attempts: int
    reached: bool
    occluder: PlacedOccluder | None = None

    def merge(self, retry: ControlRecord) -> ControlRecord:
        """This record followed by ``retry`` (the same frame again, in a fresh scene): the
        views of both, the retry's occluder and outcome."""
        return ControlRecord(self.attempts + retry.attempts, retry.reached, retry.occluder)


class ViewOutcome(NamedTuple):
    """What one candidate view reaches: the worst target's distance from the band (0 = all
    in it), the camera pose T_world_cam (4, 4) and the occluder placed, if any."""

    distance: float
    T_world_cam: np.ndarray
    occluder: PlacedOccluder | None

    def extra(self) -> list[tuple[Asset, np.ndarray]]:
        """The objects added to the scene for this view, as (asset, pose) pairs."""
        return [] if self.occluder is None else [(self.occluder.asset, self.occluder.pose)]


@dataclass(frozen=True)
class TargetView:
    """One candidate view of a scene's targets, measured without any occluder added.

    T_world_cam : (4, 4) camera pose.  targets : (N,) the targets' rows in the scene.
    full : (N,) their full silhouette pixel counts (of the controlled variant).
    index : the controlled target's position in ``targets``.
    box : (x, y, w, h) around every target's full silhouette: all that is rendered and counted
        while solving.  visible : (h, w) bool, the controlled target's visible pixels in the box.
    natural : (N,) the targets' O as the scene stands.
    """

    T_world_cam: np.ndarray
    targets: np.ndarray
    full: np.ndarray
    index: int
    box: tuple[int, int, int, int]
    visible: np.ndarray
    natural: np.ndarray

    @classmethod
    def measure(cls, views: SceneViews, T_world_cam: np.ndarray, targets: np.ndarray,
                target: int, variant: OcclusionVariant) -> TargetView | None:
        """The view of ``targets`` from T_world_cam, controlling scene row ``target``; None when
        that target is not in view at all."""
        silhouettes = views.full_px(T_world_cam, list(targets))
        match variant:
            case "inframe":
                full = silhouettes.full_px
            case "trunc":
                full = silhouettes.full_px_trunc
            case _:
                assert_never(variant)
        index = list(targets).index(target)
        if full[index] == 0:
            return None
        box = union_box(silhouettes.bbox_full)
        crop = _crop(views, T_world_cam, box, ())
        return cls(T_world_cam, targets, full, index, box, crop == targets[index] + 1,
                   _occlusion(crop, targets, full))

    @property
    def natural_target(self) -> float:
        """The controlled target's O as the scene stands."""
        return float(self.natural[self.index])

    def occlusion(self, views: SceneViews,
                  extra: Sequence[tuple[Asset, np.ndarray]]) -> np.ndarray:
        """(N,) the targets' O with ``extra`` (asset, world pose) objects placed."""
        return _occlusion(_crop(views, self.T_world_cam, self.box, extra), self.targets,
                          self.full)

    def max_cover(self, asset: Asset, pose_world: np.ndarray, K: Intrinsics) -> float:
        """An upper bound on the O an occluder at this pose adds to the target: its visible
        pixels inside the occluder's projected convex hull, over its full pixels (no render:
        one filled polygon)."""
        hull = transform_points(hull_vertices(asset),
                                np.linalg.inv(self.T_world_cam) @ pose_world)
        if np.any(hull[:, 2] <= 1e-3):
            return 1.0
        corner = np.array(self.box[:2])
        polygon = cv2.convexHull(np.round(K.project(hull) - corner).astype(np.int32))
        canvas = np.zeros(self.visible.shape, np.uint8)
        cv2.fillConvexPoly(canvas, polygon, 1)
        return np.count_nonzero(self.visible & canvas.astype(bool)) / self.full[self.index]


def _crop(views: SceneViews, T_world_cam: np.ndarray, box: tuple[int, int, int, int],
          extra: Sequence[tuple[Asset, np.ndarray]]) -> np.ndarray:
    """The (h, w) instance image crop ``box`` with ``extra`` objects placed."""
    with views.placed(extra) as nodes:
        return views.instance_crop(T_world_cam, box, nodes)


def _occlusion(crop: np.ndarray, targets: np.ndarray, full: np.ndarray) -> np.ndarray:
    counts = np.bincount(crop.ravel(), minlength=256)
    return occlusion_factor(counts[targets + 1], full)


class OcclusionController:
    """Finds views (and occluder placements) of a scene's targets in a requested band."""

    def __init__(self, views: SceneViews, physics: Physics, catalog: Catalog):
        self.views, self.physics, self.catalog = views, physics, catalog

    def view(self, scene: Scene, request: OcclusionRequest, rng: np.random.Generator
             ) -> tuple[View, ControlRecord]:
        """The rendered view (``SceneViews.render``) closest to the band among at most
        MAX_VIEWS tried, and how it was reached."""
        targets = np.flatnonzero(scene.is_target)
        # low views every other try, where a resting occluder may be needed; the others from
        # anywhere (clutter and bin walls often hide too much of a target seen from low)
        samplers = [LOW_VIEWS, ViewSampler()] if request.lo > 0.05 else [ViewSampler()]
        best: ViewOutcome | None = None
        attempts = 0
        while attempts < MAX_VIEWS:
            attempts += 1
            target = int(rng.choice(targets))
            T = samplers[attempts % len(samplers)].sample(rng, scene.poses[target, :3, 3])
            outcome = self._solve(scene, T, target, targets, request,
                                  request.placements(attempts), rng)
            if outcome is None:
                continue
            if best is None or outcome.distance < best.distance:
                best = outcome
            if outcome.distance == 0.0:
                break
        if best is None:  # no view showed a target at all: keep the last one, uncontrolled
            best = ViewOutcome(1.0, T, None)
        view = self.views.render(best.T_world_cam, extra=best.extra())
        return view, ControlRecord(attempts, best.distance == 0.0, best.occluder)

    # -- one view ---------------------------------------------------------------------------
    def _solve(self, scene: Scene, T: np.ndarray, target: int, targets: np.ndarray,
               request: OcclusionRequest, placements: tuple[Placement, ...],
               rng: np.random.Generator) -> ViewOutcome | None:
        """What this view reaches, with an occluder if one is needed and found; None when the
        view does not show the target."""
        view = TargetView.measure(self.views, T, targets, target, request.variant)
        if view is None:
            return None
        worst = max(request.distance(o) for o in view.natural)
        if worst == 0.0 or view.natural.max() > request.hi:
            return ViewOutcome(worst, T, None)
        in_scene = {a.name for a in scene.objects}
        free = [self.catalog.get(n) for n in self.catalog.names if n not in in_scene]
        big = [a for a in free if radius(a) >= 0.5 * radius(scene.objects[target])] or free
        for placement in placements:
            for k in rng.choice(len(big), OCCLUDERS_PER_VIEW[placement]):
                pose = self._place(placement, big[k], scene, target, view, request, rng)
                if pose is not None:
                    return ViewOutcome(0.0, T, PlacedOccluder(big[k], pose, placement))
        return ViewOutcome(worst, T, None)

    def _place(self, placement: Placement, asset: Asset, scene: Scene, target: int,
               view: TargetView, request: OcclusionRequest,
               rng: np.random.Generator) -> np.ndarray | None:
        """A (4, 4) world pose for ``asset`` that puts every target in the band, or None."""
        match placement:
            case "resting":
                make = resting_line
            case "floating":
                make = floating_line
            case _:
                assert_never(placement)
        drawn = (make(asset, scene.objects[target], scene.poses[target], view.T_world_cam, rng)
                 for _ in range(CANDIDATES[placement]))
        lines: list[OccluderLine] = [line for line in drawn if line is not None]
        if not lines:
            return None
        # the candidate (resting pose, yaw, distance) that can hide the most of the target
        K = self.views.renderer.intrinsics
        cover = [view.max_cover(asset, line.pose(0.0), K) for line in lines]
        line = lines[int(np.argmax(cover))]
        if view.natural_target + max(cover) < request.lo:
            return None  # its projected hull cannot hide enough of the target
        for sign in (1.0, -1.0):
            def occlusion_at(s: float, sign: float = sign) -> float:
                return float(view.occlusion(self.views, [(asset, line.pose(sign * s))])[
                    view.index])

            root = regula_falsi(occlusion_at, line.reach, view.natural_target, request,
                                SOLVER_STEPS)
            if root is None:
                continue
            pose = line.pose(sign * root.x)
            if placement == "resting" and not footprint_within(
                    asset, pose, scene.support[0].size[:2] / 2):
                continue
            if self.physics.collides(asset, pose):
                continue
            if all(request.contains(o) for o in view.occlusion(self.views, [(asset, pose)])):
                return pose
        return None
