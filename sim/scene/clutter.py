"""Cluttered scenes: a support (table top or bin) with targets and distractors, settled.

All randomness comes from the generator passed in; the same seed gives the same scene on the
same machine (pybullet is deterministic for the same commands in the same binary).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from sim.assets import Asset, Catalog
from sim.scene.physics import Physics, PhysicsSettings
from sim.scene.upright import Obstacles, Placement, upright_poses


@dataclass(frozen=True)
class SceneConfig:
    """What a scene holds. ``distractors`` is an inclusive (min, max) count."""

    targets: tuple[str, ...] = ("035_power_drill",)
    distractors: tuple[int, int] = (3, 8)
    support: str = "random"  # "table", "bin" or "random"
    redrops: int = 3  # times a target that left the support is dropped again
    placement: Placement = "drop"
    physics: PhysicsSettings = field(default_factory=PhysicsSettings)


@dataclass
class SupportBox:
    """One box of the support: (3,) size and (3,) centre in the world frame (metres)."""

    size: np.ndarray
    centre: np.ndarray


@dataclass
class Scene:
    """A settled scene: objects with world poses, the support and its colour.

    objects : the assets in the scene, targets first.
    poses : (N, 4, 4) object-to-world poses after settling.
    is_target : (N,) bool.
    support : the boxes of the table top or bin (world frame); its top face is at z = 0.
    left_bin : objects that came to rest (partly) over the bin's walls and were removed (a
        distractor) or dropped again (a target) before the scene was kept; 0 on a table.
    """

    objects: list[Asset]
    poses: np.ndarray
    is_target: np.ndarray
    support: list[SupportBox]
    support_rgb: tuple[float, float, float]
    kind: str
    settle_steps: int
    left_bin: int = 0

    @property
    def target_centre(self) -> np.ndarray:
        """(3,) world position of the first target."""
        return self.poses[int(np.argmax(self.is_target)), :3, 3]

    def support_mesh(self) -> trimesh.Trimesh:
        boxes = [trimesh.creation.box(b.size, trimesh.transformations.translation_matrix(
            b.centre)) for b in self.support]
        mesh = trimesh.util.concatenate(boxes)
        mesh.visual.face_colors = [*(np.asarray(self.support_rgb) * 255).astype(int), 255]
        return mesh


def make_support(kind: str, rng: np.random.Generator) -> list[SupportBox]:
    """A table top (one slab) or a bin (floor and four walls); the top of the floor at z = 0."""
    sx, sy = rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.0)
    if kind == "bin":
        sx, sy = sx * 0.6, sy * 0.6
    t = 0.03
    boxes = [SupportBox(np.array([sx, sy, t]), np.array([0.0, 0.0, -t / 2]))]
    if kind == "bin":
        h = rng.uniform(0.15, 0.25)
        for axis in (0, 1):
            for sign in (-1, 1):
                size = np.array([t, sy + 2 * t, h]) if axis == 0 else np.array([sx + 2 * t, t, h])
                centre = np.zeros(3)
                centre[axis] = sign * ((sx if axis == 0 else sy) / 2 + t / 2)
                centre[2] = h / 2
                boxes.append(SupportBox(size, centre))
    return boxes


def build_scene(catalog: Catalog, config: SceneConfig, rng: np.random.Generator,
                physics: Physics | None = None) -> Scene:
    """Drop targets and distractors onto a random support (or, with ``config.placement``
    "upright", stand them on their bases) and let them settle.

    Objects that leave the support or end embedded in another are removed; a target is
    dropped (or stood) again up to ``config.redrops`` times. Raises RuntimeError when no
    target stays on the support.
    """
    own = physics is None
    physics = physics or Physics(config.physics)
    physics.reset()
    try:
        kind = config.support if config.support != "random" else rng.choice(["table", "bin"])
        support = make_support(str(kind), rng)
        for box in support:
            physics.add_static_box(box.size, box.centre)
        targets = [catalog.get(t) for t in config.targets]
        pool = [n for n in catalog.names if n not in {t.name for t in targets}]
        count = min(int(rng.integers(config.distractors[0], config.distractors[1] + 1)),
                    len(pool))
        # each object at most once per scene, as in YCB-Video (labels are class ids)
        distractors = [catalog.get(str(n)) for n in rng.choice(pool, size=count, replace=False)]
        assets = targets + distractors
        inner = support[0].size[:2] / 2
        upright = config.placement == "upright"
        poses = upright_poses(assets, inner, rng) if upright else drop_poses(assets, inner, rng)
        bodies = [physics.add_object(a, T) for a, T in zip(assets, poses)]
        kept = [True] * len(bodies)
        steps, left_bin = _settle_and_check(physics, bodies, assets, support, kept)
        for _ in range(config.redrops):
            lost = [i for i in range(len(targets)) if not kept[i]]
            if not lost:
                break
            for i in lost:
                if upright:
                    others = [j for j, k in enumerate(kept) if k]
                    pose = upright_poses([assets[i]], inner, rng, Obstacles.of(
                        [assets[j] for j in others], [physics.pose(bodies[j]) for j in others]))[0]
                else:
                    pose = _drop_pose(rng, 0.5 * _xy_range(assets[i], inner),
                                      0.5 + bounding_radius(assets[i]))
                bodies[i] = physics.add_object(assets[i], pose)
                kept[i] = True
            more_steps, more_left = _settle_and_check(physics, bodies, assets, support, kept)
            steps, left_bin = steps + more_steps, left_bin + more_left
        if not any(kept[: len(targets)]):
            raise RuntimeError("no target stayed on the support")
        keep = [i for i, k in enumerate(kept) if k]
        return Scene(
            objects=[assets[i] for i in keep],
            poses=np.stack([physics.pose(bodies[i]) for i in keep]),
            is_target=np.array([i < len(targets) for i in keep]),
            support=support,
            support_rgb=tuple(rng.uniform(0.2, 0.9, 3)),
            kind=str(kind),
            settle_steps=steps,
            left_bin=left_bin,
        )
    finally:
        if own:
            physics.close()


def _settle_and_check(physics: Physics, bodies: list[int], assets: list[Asset],
                      support: list[SupportBox], kept: list[bool]) -> tuple[int, int]:
    """Settle the bodies still kept, then drop (remove, mark not kept) those that left the
    support, came to rest (partly) over a bin's walls, or ended embedded more than 2 mm in
    another body or the support (a thin object can be wedged into a neighbour), and settle
    again what rested on them; objects over a wall are looked for again after each settle (up
    to WALL_CHECKS times). Updates ``kept`` in place; returns the steps taken and how many
    objects were over a wall."""
    live = [i for i, k in enumerate(kept) if k]
    steps = physics.settle([bodies[i] for i in live], floor_z=-0.05)
    gone = {i for i in live if not on_support(physics.pose(bodies[i]), support)}
    over_wall = _over_wall(physics, bodies, assets, support, live, gone)
    live = [i for i in live if i not in gone | over_wall]
    embedded = physics.embedded([bodies[i] for i in live])
    wedged = {i for i in live if bodies[i] in embedded}
    removed, left_bin, checks = gone | over_wall | wedged, len(over_wall), 1
    while True:
        for i in removed:
            physics.remove(bodies[i])
            kept[i] = False
        live = [i for i in live if i not in removed]
        if not (wedged or over_wall) or checks == WALL_CHECKS:
            return steps, left_bin
        steps += physics.settle([bodies[i] for i in live], floor_z=-0.05)
        over_wall = _over_wall(physics, bodies, assets, support, live, set())
        removed, wedged, left_bin, checks = over_wall, set(), left_bin + len(over_wall), checks + 1


def _over_wall(physics: Physics, bodies: list[int], assets: list[Asset],
               support: list[SupportBox], live: list[int], gone: set[int]) -> set[int]:
    return {i for i in live if i not in gone
            and not inside_walls(assets[i], physics.pose(bodies[i]), support)}


#: times a bin scene is checked for objects over its walls, each after a settle
WALL_CHECKS = 3


#: how far (m) a resting object's hull may reach past the bin's inner wall faces: contact and
#: the solver's penetration slop, not an object over the wall
WALL_TOLERANCE = 0.003


def inside_walls(asset: Asset, pose: np.ndarray, support: list[SupportBox],
                 tolerance: float = WALL_TOLERANCE) -> bool:
    """Whether all of an object's collision hull (at its (4, 4) world pose) lies within the
    bin's inner wall faces (the floor's outline), to ``tolerance``; always True on a table (one
    support box)."""
    if len(support) == 1:
        return True
    hull = np.vstack(asset.collision) @ pose[:3, :3].T + pose[:3, 3]
    return bool(np.all(np.abs(hull[:, :2]) <= support[0].size[:2] / 2 + tolerance))


def on_support(pose: np.ndarray, support: list[SupportBox]) -> bool:
    """Whether an object's origin lies above the support's floor, within its outline."""
    floor = support[0]
    x, y, z = pose[:3, 3]
    return bool(abs(x) <= floor.size[0] / 2 and abs(y) <= floor.size[1] / 2 and z > -0.01)


def bounding_radius(asset: Asset) -> float:
    """Radius (m) of the sphere about the object's origin that holds its collision pieces in
    any orientation."""
    return float(max(np.linalg.norm(p, axis=1).max() for p in asset.collision))


def drop_poses(assets: list[Asset], inner_half: np.ndarray, rng: np.random.Generator,
               gap: float = 0.01, clearance: float = 0.005) -> np.ndarray:
    """(N, 4, 4) start poses: a random orientation and (x, y) each, and the lowest height at
    which the object's bounding sphere clears the support (by ``clearance``) and the spheres
    of the objects placed before it (by ``gap``). Bodies that start interpenetrating are
    pushed apart violently and fly off the support; bodies dropped from high up take long to
    come to rest, so each sphere is dropped onto the heap below it instead of above all.
    """
    poses = []
    centres, radii = np.zeros((0, 3)), np.zeros(0)
    for asset in assets:
        r = bounding_radius(asset)
        T = _drop_pose(rng, _xy_range(asset, inner_half), 0.0)
        reach = r + radii + gap
        d2 = np.sum((centres[:, :2] - T[:2, 3]) ** 2, axis=1)
        above = d2 < reach**2
        z = max([r + clearance] + list(centres[above, 2] + np.sqrt(reach[above] ** 2
                                                                   - d2[above])))
        T[2, 3] = z
        poses.append(T)
        centres, radii = np.vstack([centres, T[:3, 3]]), np.append(radii, r)
    return np.stack(poses)


def _xy_range(asset: Asset, inner_half: np.ndarray) -> np.ndarray:
    """(2,) half-ranges of drop positions that keep the bounding sphere off the bin walls."""
    r = bounding_radius(asset)
    return np.maximum(inner_half - r, 0.0) * 0.8


def _drop_pose(rng: np.random.Generator, half_xy: np.ndarray, height: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = [*rng.uniform(-half_xy, half_xy), height]
    return T
