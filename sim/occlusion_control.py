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

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from sim.assets import Asset, Catalog
from sim.camera import ViewSampler
from sim.occlusion import occlusion_factor
from sim.physics import Physics
from sim.scene import Scene
from sim.views import SceneViews, View

MAX_VIEWS = 24  # views tried per frame
RESTING_FIRST = 4  # with --occluder auto, views tried with resting occluders only
#: occluders (object, resting pose, distance) tried per view and placement mode; a resting
#: try that cannot reach the band costs one instance pass
OCCLUDERS_PER_VIEW = {"resting": 6, "floating": 3}
#: placements (resting pose, yaw, distance; or orientation) drawn per occluder, of which the
#: one whose projected hull covers most of the target is solved for (no render to choose)
CANDIDATES = {"resting": 8, "floating": 1}
SOLVER_STEPS = 12
LOW_VIEWS = ViewSampler(elevation=(5.0, 35.0))


@dataclass(frozen=True)
class OcclusionRequest:
    """The band [lo, hi] a frame's targets must fall in; ``level`` is the value aimed at
    (recorded as ``occlusion_target``); ``variant`` is ``inframe`` (O) or ``trunc``
    (truncation-aware O); ``occluder`` is ``auto``, ``resting`` or ``floating``."""

    lo: float
    hi: float
    level: float
    variant: str = "inframe"
    occluder: str = "auto"

    def contains(self, o: float) -> bool:
        return self.lo - 1e-9 <= o <= self.hi + 1e-9

    def distance(self, o: float) -> float:
        return max(self.lo - o, o - self.hi, 0.0)


def frame_requests(frames: int, rng: np.random.Generator, band: tuple[float, float] | None,
                   uniform: tuple[float, float] | None, tolerance: float, variant: str,
                   occluder: str) -> list[OcclusionRequest] | None:
    """Per frame of a shard: the band (``--occlusion LO:HI``), or levels stratified over
    ``uniform`` (``--occlusion-dist uniform:LO:HI``: one level per 1/frames of the range, in
    random order, each with +-tolerance); None without occlusion control."""
    if band is not None:
        lo, hi = band
        return [OcclusionRequest(lo, hi, (lo + hi) / 2, variant, occluder)] * frames
    if uniform is None:
        return None
    lo, hi = uniform
    levels = lo + (hi - lo) * (rng.permutation(frames) + rng.uniform(size=frames)) / frames
    return [OcclusionRequest(max(0.0, v - tolerance), min(1.0, v + tolerance), float(v),
                             variant, occluder) for v in levels]


def placement_modes(occluder: str, attempt: int) -> tuple[str, ...]:
    """Occluder placements tried in view ``attempt`` (from 1): ``auto`` tries resting ones
    alone for the first RESTING_FIRST views, then floating ones after them."""
    if occluder != "auto":
        return (occluder,)
    return ("resting",) if attempt <= RESTING_FIRST else ("resting", "floating")


@dataclass
class ControlRecord:
    """How a frame's occlusion was reached: views tried, the occluder placed (if any)."""

    attempts: int
    occluder: str  # "none", "resting" or "floating"
    reached: bool  # whether every target is in the band


_RESTING: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def resting_poses(asset: Asset) -> tuple[np.ndarray, np.ndarray]:
    """(S, 4, 4) stable poses of an asset on the plane z = 0, its footprint centred on the
    origin, and (S,) their probabilities (trimesh's quasi-static estimate); cached by name."""
    if asset.name not in _RESTING:
        _RESTING[asset.name] = _stable_poses(asset)
    return _RESTING[asset.name]


def _stable_poses(asset: Asset) -> tuple[np.ndarray, np.ndarray]:
    transforms, probs = asset.mesh.compute_stable_poses(n_samples=1, threshold=0.02)
    out = []
    for T in transforms:
        T = np.array(T, float)
        lo, hi = asset.mesh.copy().apply_transform(T).bounds
        T[:2, 3] -= (lo[:2] + hi[:2]) / 2
        T[2, 3] -= lo[2]
        out.append(T)
    return np.stack(out), np.asarray(probs, float) / np.sum(probs)


def radius(asset: Asset) -> float:
    """Bounding-sphere radius (metres)."""
    return float(np.linalg.norm(asset.extents)) / 2


def footprint_radius(asset: Asset, pose: np.ndarray) -> float:
    """Largest horizontal distance (metres) of the posed asset's hull from its origin."""
    hull = np.asarray(asset.mesh.convex_hull.vertices) @ pose[:3, :3].T
    return float(np.linalg.norm(hull[:, :2], axis=1).max())


def solve_offset(measure, s_max: float, natural: float, request: OcclusionRequest):
    """An offset s in [0, s_max] with measure(s) in the band; returns (s, O) or None.

    measure(0) is the occluder centred on the line of sight; at s_max it no longer overlaps
    the target, so measure(s_max) = ``natural`` (not rendered). Regula falsi with the
    Illinois rule on measure(s) - level: O(s) is smooth, and this takes 2 to 4 instance
    passes where bisection takes 6 to 8."""
    a, fa = 0.0, measure(0.0) - request.level
    if request.contains(fa + request.level):
        return 0.0, fa + request.level
    if fa + request.level < request.lo:
        return None
    b, fb = s_max, natural - request.level
    side = 0
    for _ in range(SOLVER_STEPS):
        m = (a * fb - b * fa) / (fb - fa) if fb != fa else (a + b) / 2
        fm = measure(m) - request.level
        if request.contains(fm + request.level):
            return m, fm + request.level
        if fm > 0:
            a, fa = m, fm
            fb, side = (fb / 2, 1) if side == 1 else (fb, 1)
        else:
            b, fb = m, fm
            fa, side = (fa / 2, -1) if side == -1 else (fa, -1)
    return None


@dataclass
class _ViewState:
    """One candidate view: camera pose T (4, 4), the targets' rows and full silhouette pixel
    counts (of the controlled variant), the controlled target's position i in them, the box
    (x, y, w, h) that holds every target's full silhouette (all that is rendered and counted
    while solving), and the controlled target's natural occlusion."""

    T: np.ndarray
    targets: np.ndarray
    full: np.ndarray
    i: int
    box: tuple[int, int, int, int]
    natural: float = 0.0
    visible: np.ndarray | None = None  # the target's visible pixels in the box, no occluder

    def occlusion(self, views: SceneViews, extra=()) -> np.ndarray:
        """The targets' O with ``extra`` (asset, world pose) objects placed."""
        with views.placed(extra) as nodes:
            crop = views.instance_crop(self.T, self.box, nodes)
        if self.visible is None:
            self.visible = crop == self.targets[self.i] + 1
        counts = np.bincount(crop.ravel(), minlength=256)
        return occlusion_factor(counts[self.targets + 1], self.full)

    def max_cover(self, occluder: Asset, pose_world: np.ndarray, views: SceneViews) -> float:
        """An upper bound on the O an occluder at this pose adds to the target: its visible
        pixels inside the occluder's projected convex hull, over its full pixels (no render:
        one filled polygon)."""
        K = views.renderer.intrinsics
        T_cam = np.linalg.inv(self.T) @ pose_world
        hull = np.asarray(occluder.mesh.convex_hull.vertices) @ T_cam[:3, :3].T + T_cam[:3, 3]
        if np.any(hull[:, 2] <= 1e-3):
            return 1.0
        corner = np.array(self.box[:2])
        polygon = cv2.convexHull(np.round(K.project(hull) - corner).astype(np.int32))
        canvas = np.zeros(self.visible.shape, np.uint8)
        cv2.fillConvexPoly(canvas, polygon, 1)
        return np.count_nonzero(self.visible & canvas.astype(bool)) / self.full[self.i]


def union_box(boxes: np.ndarray) -> tuple[int, int, int, int]:
    """(x, y, w, h) around the non-empty (x, y, w, h) boxes."""
    boxes = boxes[boxes[:, 2] > 0]
    x0, y0 = boxes[:, :2].min(axis=0)
    x1, y1 = (boxes[:, :2] + boxes[:, 2:]).max(axis=0)
    return int(x0), int(y0), int(x1 - x0), int(y1 - y0)


class OcclusionController:
    """Finds views (and occluder placements) of a scene's targets in a requested band."""

    def __init__(self, views: SceneViews, physics: Physics, catalog: Catalog):
        self.views, self.physics, self.catalog = views, physics, catalog

    def view(self, scene: Scene, request: OcclusionRequest, rng: np.random.Generator,
             **render_kwargs) -> tuple[View, ControlRecord]:
        targets = np.flatnonzero(scene.is_target)
        # low views every other try, where a resting occluder may be needed; the others from
        # anywhere (clutter and bin walls often hide too much of a target seen from low)
        samplers = [LOW_VIEWS, ViewSampler()] if request.lo > 0.05 else [ViewSampler()]
        best = None  # (distance from band, T, extra, mode)
        attempts = 0
        while attempts < MAX_VIEWS:
            attempts += 1
            t = int(rng.choice(targets))
            T = samplers[attempts % len(samplers)].sample(rng, scene.poses[t, :3, 3])
            found = self._solve(scene, T, t, targets, request,
                                placement_modes(request.occluder, attempts), rng)
            if found is None:
                continue
            distance, extra, mode = found
            if best is None or distance < best[0]:
                best = (distance, T, extra, mode)
            if distance == 0.0:
                break
        if best is None:  # no view showed a target at all: keep the last one, uncontrolled
            best = (1.0, T, [], "none")
        distance, T, extra, mode = best
        return (self.views.render(T, extra=extra, rng=rng, **render_kwargs),
                ControlRecord(attempts, mode, distance == 0.0))

    # -- one view ---------------------------------------------------------------------------
    def _solve(self, scene, T, t, targets, request, modes, rng):
        """(distance of the worst target from the band, extra objects, mode) for this view,
        or None when the view shows no target."""
        sil = self.views.full_px(T, list(targets))
        full = sil.full_px if request.variant == "inframe" else sil.full_px_trunc
        i = list(targets).index(t)
        if full[i] == 0:
            return None
        view = _ViewState(T, targets, full, i, union_box(sil.bbox_full))
        natural = view.occlusion(self.views)
        worst = max(request.distance(o) for o in natural)
        if worst == 0.0 or natural.max() > request.hi:
            return worst, [], "none"
        view.natural = float(natural[i])
        free = [self.catalog.get(n) for n in self.catalog.names
                if n not in {a.name for a in scene.objects}]
        big = [a for a in free if radius(a) >= 0.5 * radius(scene.objects[t])] or free
        for mode in modes:
            for k in rng.choice(len(big), OCCLUDERS_PER_VIEW[mode]):
                placed = self._place(mode, big[k], scene, t, view, request, rng)
                if placed is not None:
                    return 0.0, [(big[k], placed)], mode
        return worst, [], "none"

    def _place(self, mode, occluder, scene, t, view: _ViewState, request, rng):
        """A pose for the occluder that puts every target in the band, or None."""
        make = self._resting if mode == "resting" else self._floating
        candidates = [c for c in (make(occluder, scene, view.T, t, rng)
                                  for _ in range(CANDIDATES[mode])) if c is not None]
        if not candidates:
            return None
        # the candidate (resting pose, yaw, distance) that can hide the most of the target
        cover = [view.max_cover(occluder, pose_of(0.0), self.views) for pose_of, _ in candidates]
        pose_of, s_max = candidates[int(np.argmax(cover))]
        if view.natural + max(cover) < request.lo:
            return None  # its projected hull cannot hide enough of the target
        for sign in (1.0, -1.0):
            def measure(s, sign=sign):
                return float(view.occlusion(self.views, [(occluder, pose_of(sign * s))])[
                    view.i])

            found = solve_offset(measure, s_max, view.natural, request)
            if found is None:
                continue
            pose = pose_of(sign * found[0])
            if mode == "resting" and not self._on_support(occluder, pose, scene):
                continue
            if self.physics.collides(occluder, pose):
                continue
            if all(request.contains(o) for o in view.occlusion(self.views, [(occluder, pose)])):
                return pose
        return None

    def _resting(self, occluder, scene, T, t, rng):
        """Poses on the support between target and camera, by lateral offset s (metres)."""
        centre = scene.poses[t, :3, 3]
        towards = (T[:3, 3] - centre)[:2]
        if np.linalg.norm(towards) < 1e-6:
            return None
        towards /= np.linalg.norm(towards)
        across = np.array([-towards[1], towards[0]])
        poses, probs = resting_poses(occluder)
        rest = poses[rng.choice(len(poses), p=probs)]
        yaw = np.eye(4)
        yaw[:3, :3] = Rotation.from_euler("z", rng.uniform(0, 2 * np.pi)).as_matrix()
        rest = yaw @ rest
        # as near the target as the footprints allow: the line of sight rises with the
        # distance from the target, and the occluder must reach it (collisions are checked)
        ground = centre[:2] + towards * rng.uniform(0.6, 1.0) * (
            footprint_radius(scene.objects[t], scene.poses[t]) + footprint_radius(occluder, rest))
        r_t, r_o = radius(scene.objects[t]), radius(occluder)

        def pose_of(s: float) -> np.ndarray:
            P = rest.copy()
            P[:2, 3] += ground + s * across
            return P

        return pose_of, r_t + r_o + 0.02

    def _floating(self, occluder, scene, T, t, rng):
        """Poses in mid-air between camera and target, by offset s across the line of sight."""
        T_cam_world = np.linalg.inv(T)
        c = T_cam_world[:3, :3] @ scene.poses[t, :3, 3] + T_cam_world[:3, 3]
        D = float(np.linalg.norm(c))
        r_t, r_o = radius(scene.objects[t]), radius(occluder)
        depth = min(D * r_o / (1.2 * r_t), D - r_t - r_o - 0.02)
        if depth < 0.15:
            return None
        ray = c / D
        across = np.cross(ray, rng.normal(size=3))
        across /= np.linalg.norm(across)
        R = Rotation.random(random_state=rng).as_matrix()

        def pose_of(s: float) -> np.ndarray:
            P = np.eye(4)
            P[:3, :3], P[:3, 3] = R, ray * depth + s * across
            return T @ P

        return pose_of, 1.5 * (r_t * depth / D + r_o)

    @staticmethod
    def _on_support(occluder: Asset, pose: np.ndarray, scene: Scene) -> bool:
        """Whether the occluder's footprint lies within the support's floor."""
        hull = np.asarray(occluder.mesh.convex_hull.vertices) @ pose[:3, :3].T + pose[:3, 3]
        half = scene.support[0].size[:2] / 2
        return bool(np.all(np.abs(hull[:, :2]) <= half))
