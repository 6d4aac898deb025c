"""Physics with pybullet (DIRECT, one client per instance): drop objects on a support, settle.

Dynamic bodies use the assets' convex collision pieces as one compound shape (a concave
triangle mesh falls through the floor; docs/design.md). The final poses are what is rendered and
stored; nothing relies on re-simulating them.
"""

from __future__ import annotations

import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from sim.assets import Asset
from sim.core.quiet import quiet_import

pb = quiet_import("pybullet")  # without its build banner on the terminal


@dataclass(frozen=True)
class PhysicsSettings:
    """Everything that decides the simulation (recorded in the shard config)."""

    timestep: float = 1.0 / 120.0  # stable for these convex pieces (test_physics checks it)
    gravity: float = -9.81
    linear_damping: float = 0.04
    angular_damping: float = 0.04
    friction: float = 0.6
    restitution: float = 0.0
    # Without rolling and spinning resistance, cans, bowls and mugs rock and spin on the spot
    # for seconds below the linear but above the angular rest threshold (settling took ~1,000
    # steps of 1/240 s); 1 mm lets them stop as real ones do.
    rolling_friction: float = 0.001  # m: resistance to rolling ...
    spinning_friction: float = 0.001  # m: ... and to spinning about the contact normal
    rest_linear: float = 0.01  # m/s: a body is at rest below this speed ...
    rest_angular: float = 0.15  # rad/s: ... and this angular speed ...
    rest_checks: int = 4  # ... at this many consecutive checks,
    check_every: int = 3  # made every this many steps (25 ms apart) ...
    max_steps: int = 720  # ... for 6 s of simulated time at most
    solver_iterations: int = 25  # pybullet's default 50: as valid here (test_physics), faster
    # Share of a contact's penetration corrected per step (pybullet's default 0.2 left thin
    # objects such as the marker 5 mm deep in a neighbour or a bin wall at 1/120 s steps).
    contact_erp: float = 0.4

    def to_json(self) -> dict:
        return asdict(self)


class Physics:
    """A pybullet world: a static support and dynamic objects."""

    def __init__(self, settings: PhysicsSettings = PhysicsSettings()):
        self.settings = settings
        self.client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, settings.gravity, physicsClientId=self.client)
        pb.setTimeStep(settings.timestep, physicsClientId=self.client)
        self._shapes: dict[str, int] = {}
        self._pieces: dict[str, Path] = {}  # OBJ files outlive ``reset``: written once per asset
        self._tmp = tempfile.TemporaryDirectory(prefix="rotsim-physics-")
        self._configure()

    def close(self) -> None:
        if self.client is not None:
            pb.disconnect(self.client)
            self.client = None
            self._tmp.cleanup()

    def __enter__(self) -> Physics:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def reset(self) -> None:
        """Remove every body (collision shapes stay cached)."""
        pb.resetSimulation(physicsClientId=self.client)
        self._configure()
        self._shapes.clear()

    def _configure(self) -> None:
        s = self.settings
        pb.setGravity(0, 0, s.gravity, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(fixedTimeStep=s.timestep,
                                     numSolverIterations=s.solver_iterations,
                                     contactERP=s.contact_erp,
                                     physicsClientId=self.client)

    # -- bodies -----------------------------------------------------------------------------
    def add_static_box(self, size, position) -> int:
        """A fixed box of (3,) size (metres) centred at ``position`` (world)."""
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(np.asarray(size) / 2),
                                        physicsClientId=self.client)
        body = pb.createMultiBody(0, shape, basePosition=list(position),
                                  physicsClientId=self.client)
        self._set_contact(body)
        return body

    def add_object(self, asset: Asset, pose_world: np.ndarray) -> int:
        """A dynamic body for the asset at a (4, 4) object-to-world pose."""
        if asset.name not in self._shapes:
            self._shapes[asset.name] = pb.createCollisionShape(
                pb.GEOM_MESH, fileName=str(self._pieces_obj(asset)),
                physicsClientId=self.client)
        pos, quat = _pose_to_pb(pose_world)
        body = pb.createMultiBody(asset.mass, self._shapes[asset.name], basePosition=pos,
                                  baseOrientation=quat, physicsClientId=self.client)
        pb.changeDynamics(body, -1, linearDamping=self.settings.linear_damping,
                          angularDamping=self.settings.angular_damping,
                          physicsClientId=self.client)
        self._set_contact(body)
        return body

    def collides(self, asset: Asset, pose_world: np.ndarray, tolerance: float = 0.002) -> bool:
        """Whether the asset at a (4, 4) pose would interpenetrate any body of the world by
        more than ``tolerance`` metres (resting contact with the support is not a collision).
        The world is left as it was."""
        body = self.add_object(asset, pose_world)
        try:
            return any(self.penetration(body, o) > tolerance for o in self._bodies() if o != body)
        finally:
            self.remove(body)

    def embedded(self, bodies: list[int], tolerance: float = 0.002) -> set[int]:
        """Those of ``bodies`` that interpenetrate another body of the world by more than
        ``tolerance`` metres: of two of ``bodies``, the later one in the list; of a body and
        the support, the body."""
        rank = {b: i for i, b in enumerate(bodies)}
        out = set()
        for a in bodies:
            for o in self._bodies():
                if o != a and rank.get(o, -1) < rank[a] and self.penetration(a, o) > tolerance:
                    out.add(a)
        return out

    def _bodies(self) -> list[int]:
        return [pb.getBodyUniqueId(i, physicsClientId=self.client)
                for i in range(pb.getNumBodies(physicsClientId=self.client))]

    def remove(self, body: int) -> None:
        pb.removeBody(body, physicsClientId=self.client)

    def pose(self, body: int) -> np.ndarray:
        """(4, 4) object-to-world pose of a body."""
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(quat).as_matrix()
        T[:3, 3] = pos
        return T

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)

    def settle(self, bodies: list[int], floor_z: float = -np.inf) -> int:
        """Step until every body is at rest (or the step cap); returns the steps taken.

        Rest is checked every ``check_every`` steps: a body is at rest when its speeds are
        under the thresholds at ``rest_checks`` consecutive checks. Bodies that fell below
        ``floor_z`` (they left the support) are not waited for.
        """
        s = self.settings
        calm = 0
        for step in range(s.check_every, s.max_steps + 1, s.check_every):
            self.step(s.check_every)
            moving = [b for b in bodies if self._z(b) >= floor_z]
            speeds = [pb.getBaseVelocity(b, physicsClientId=self.client) for b in moving]
            still = all(np.linalg.norm(v) < s.rest_linear and np.linalg.norm(w) < s.rest_angular
                        for v, w in speeds)
            calm = calm + 1 if still else 0
            if calm >= s.rest_checks:
                return step
        return s.max_steps

    def _z(self, body: int) -> float:
        return pb.getBasePositionAndOrientation(body, physicsClientId=self.client)[0][2]

    def penetration(self, a: int, b: int) -> float:
        """Deepest interpenetration of two bodies in metres (0 when apart or touching)."""
        pts = pb.getClosestPoints(a, b, 0.0, physicsClientId=self.client)
        return max([0.0] + [-p[8] for p in pts])

    # -- helpers ----------------------------------------------------------------------------
    def _set_contact(self, body: int) -> None:
        s = self.settings
        pb.changeDynamics(body, -1, lateralFriction=s.friction, restitution=s.restitution,
                          rollingFriction=s.rolling_friction,
                          spinningFriction=s.spinning_friction, physicsClientId=self.client)

    def _pieces_obj(self, asset: Asset) -> Path:
        """The convex pieces as one OBJ, an ``o`` group each: pybullet's compound of hulls."""
        if asset.name in self._pieces:
            return self._pieces[asset.name]
        path = Path(self._tmp.name) / f"{asset.name}.obj"
        lines, offset = [], 1
        for k, piece in enumerate(asset.collision):
            hull = trimesh.convex.convex_hull(piece)
            lines.append(f"o piece{k}")
            lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in hull.vertices]
            lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in hull.faces]
            offset += len(hull.vertices)
        path.write_text("\n".join(lines) + "\n")
        self._pieces[asset.name] = path
        return path


def _pose_to_pb(T: np.ndarray) -> tuple[list[float], list[float]]:
    T = np.asarray(T, float)
    return T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist()
