"""The Asset record: everything the simulator, renderer and evaluator need about one object."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # imported where meshes are made: the catalogue's names do not need it
    import trimesh


class AssetError(ValueError):
    """A model that cannot be used: names the file and the reason."""


@dataclass(frozen=True)
class Symmetry:
    """Rotational symmetry group of an object, in its own frame.

    discrete : (G, 3, 3) float, the group's discrete elements, identity first.
    axis : (3,) float or None, a continuous symmetry axis through the origin (rotations by any
        angle about it leave the object unchanged); combined with every discrete element.
    """

    discrete: np.ndarray = field(default_factory=lambda: np.eye(3)[None])
    axis: np.ndarray | None = None

    @property
    def kind(self) -> str:
        if self.axis is not None:
            return "continuous"
        return "discrete" if len(self.discrete) > 1 else "none"

    def describe(self) -> str:
        if self.kind == "none":
            return "none"
        if self.kind == "discrete":
            return f"discrete ({len(self.discrete)})"
        flips = f" x {len(self.discrete)}" if len(self.discrete) > 1 else ""
        axis = "xyz"[int(np.argmax(np.abs(self.axis)))]
        return f"continuous ({axis}){flips}"

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "discrete": np.round(self.discrete, 9).tolist(),
            "axis": None if self.axis is None else np.asarray(self.axis).tolist(),
        }

    def to_bop(self) -> dict:
        """BOP's ``symmetries_discrete`` (flattened 4x4, identity left out) and
        ``symmetries_continuous`` (axis, offset in mm) for ``models_info.json``; the rotations
        act about the origin."""
        discrete = []
        for R in self.discrete[1:]:
            T = np.eye(4)
            T[:3, :3] = R
            discrete.append(np.round(T, 9).ravel().tolist())
        continuous = [] if self.axis is None else [
            {"axis": np.asarray(self.axis, float).tolist(), "offset": [0.0, 0.0, 0.0]}]
        return {"symmetries_discrete": discrete, "symmetries_continuous": continuous}

    @classmethod
    def from_json(cls, d: dict) -> Symmetry:
        axis = d.get("axis")
        return cls(np.asarray(d["discrete"], float), None if axis is None else np.asarray(axis))


@dataclass
class Asset:
    """One object of the catalogue.

    name : YCB-Video style name (``035_power_drill``).
    class_id : YCB-Video class id (1..21), or 22+ for objects outside that set.
    mesh : render mesh in metres, in the object frame (colours in its visual).
    collision : convex pieces for physics, each a (V, 3) float array of hull vertices (metres).
    mass : kilograms.
    symmetry : its rotational symmetry group.
    model_points : (N, 3) float, points on the surface for ADD / ADD-S (metres).
    source : ``builtin`` or the folder the model was loaded from.
    """

    name: str
    class_id: int
    mesh: trimesh.Trimesh
    collision: list[np.ndarray]
    mass: float
    symmetry: Symmetry
    model_points: np.ndarray
    source: str = "builtin"

    @property
    def extents(self) -> np.ndarray:
        """(3,) float: axis-aligned bounding-box size in the object frame (metres)."""
        return self.mesh.extents

    @property
    def diameter(self) -> float:
        """Largest distance between two model points (metres), as BOP defines it."""
        from scipy.spatial.distance import pdist

        pts = self.model_points[:: max(1, len(self.model_points) // 1000)]
        return float(pdist(pts).max())

    def model_digest(self) -> str:
        """16 hex digits of sha256 over the render mesh: its vertices rounded to the micrometre
        (int64) and its faces. Identifies the shape a scene file's poses are of; the rounding
        keeps a model rebuilt with last-bit differences the same model."""
        vertices = np.round(np.asarray(self.mesh.vertices, np.float64) * 1e6).astype(np.int64)
        faces = np.asarray(self.mesh.faces, np.int64)
        return hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest()[:16]

    def points_hash(self) -> str:
        """sha256 of the model points (float32): identifies the object frame of a model."""
        return hashlib.sha256(np.ascontiguousarray(self.model_points, np.float32)).hexdigest()
