"""Checkpoints: written atomically, loaded with ``weights_only=True``, carrying the identity of
the object frame they were trained in (so eval can refuse test data in another frame)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import torch

from sim.core.geometry import surface_distance

FORMAT = "rotsim.checkpoint/1"
#: Model points that agree within this (metres) are the same geometry whatever their order:
#: text round trips (points.xyz) and float32 storage change the bytes, not the points.
SAME_POINTS_M = 1e-5
#: Two models are the same object in the same frame when their points lie on the object's
#: surface within this (metres). The built-ins as manifold3d 3.5.5 and 4.0.0 triangulate them
#: have the same surfaces (each build's points lie within 1e-7 m of the other's mesh), while
#: points sampled on them differ by millimetres; scaling the drill by 1 % moves its points up to
#: 1.3 mm off the surface, by 0.3 % up to 0.4 mm (measured on the 2,620 model points;
#: tests/learn/test_checkpoint.py refuses 1 %).
SAME_SURFACE_M = 3e-4
#: ... and when the points of each cover the other's: no point of one is farther than this
#: fraction of the object's size (the smaller bounding-box diagonal of the two point sets) from
#: the nearest point of the other (a part missing on one side leaves a hole). The 3.5.5 and
#: 4.0.0 samples of 2,620 points of every built-in leave gaps of at most 4.2 % of its size in
#: each other.
COVER_FRACTION = 0.06

def rotsim_version() -> str:
    try:
        return version("rotsim")
    except PackageNotFoundError:
        return "unknown"


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or does not fit: names the file and why."""


@dataclass(frozen=True)
class ObjectIdentity:
    """What fixes the object frame a network predicts in.

    symmetry: the asset's ``Symmetry.to_json()``; points_hash: sha256 of its model points;
    points: the model points themselves ((N, 3) float32 metres; a tensor in checkpoints;
    None in checkpoints written before they were stored); mesh: the object's surface
    (``trimesh.Trimesh``, metres) where the identity comes from an asset, never stored. The
    points and the surface decide ``same_frame``."""

    name: str
    class_id: int
    asset_source: str
    points_hash: str
    symmetry: dict
    points: np.ndarray | torch.Tensor | None = field(default=None, compare=False, repr=False)
    mesh: object | None = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict:
        """The identity for reports (without the points)."""
        return dict(name=self.name, class_id=self.class_id, asset_source=self.asset_source,
                    points_hash=self.points_hash, symmetry=self.symmetry)

    def to_checkpoint(self) -> dict:
        """The identity as a checkpoint stores it: ``to_dict`` plus the points (a tensor)."""
        points = None if self.points is None else torch.as_tensor(
            np.asarray(self.points, np.float32))
        return {**self.to_dict(), "points": points}

    @classmethod
    def of_asset(cls, asset, source: str) -> ObjectIdentity:
        return cls(asset.name, asset.class_id, source, asset.points_hash(),
                   asset.symmetry.to_json(), np.asarray(asset.model_points, np.float32),
                   getattr(asset, "mesh", None))

    def same_frame(self, other: ObjectIdentity) -> bool:
        """Whether both describe the same surface in the same frame (``frame_mismatch`` is
        None)."""
        return self.frame_mismatch(other) is None

    def frame_mismatch(self, other: ObjectIdentity) -> str | None:
        """Why the two are not the same object in the same frame, None when they are.

        The same points (every point of each within SAME_POINTS_M of one of the other's, in
        any order) decide at once. Otherwise the surface decides, so that a re-triangulation
        of the same solid (which moves sampled points by millimetres) is still the same
        object: both sides' points must lie within SAME_SURFACE_M of each mesh there is (a
        side's own points off its own mesh, e.g. a moved points.xyz, are another frame too),
        and the two point sets must cover each other (COVER_FRACTION). Without points on
        either side, the points hashes decide."""
        if self.points is None or other.points is None:
            return None if self.points_hash == other.points_hash else \
                f"model points hash {self.points_hash[:12]} != {other.points_hash[:12]}"
        a, b = (np.asarray(p, np.float64).reshape(-1, 3) for p in (self.points, other.points))
        from scipy.spatial import cKDTree

        tree_a, tree_b = cKDTree(a), cKDTree(b)
        b_to_a, a_to_b = tree_a.query(b)[0], tree_b.query(a)[0]
        if len(a) == len(b) and max(b_to_a.max(), a_to_b.max()) <= SAME_POINTS_M:
            return None
        surfaces = [mesh for mesh in (other.mesh, self.mesh) if mesh is not None]
        if not surfaces:
            return (f"model points differ by up to {1000 * max(b_to_a.max(), a_to_b.max()):.2f}"
                    " mm and neither side has a surface to compare them with")
        for mesh in surfaces:  # both point sets on each surface there is
            off = max(surface_distance(mesh.vertices, mesh.faces, p).max() for p in (a, b))
            if off > SAME_SURFACE_M:
                return (f"model points lie up to {1000 * off:.2f} mm off the object's surface "
                        f"(at most {1000 * SAME_SURFACE_M:g} mm)")
        diameter = min(np.linalg.norm(np.ptp(p, axis=0)) for p in (a, b))
        gap = max(b_to_a.max(), a_to_b.max())
        if gap > COVER_FRACTION * diameter:
            return (f"model points leave a gap of {1000 * gap:.1f} mm in the other's (at most "
                    f"{100 * COVER_FRACTION:g} % of the {1000 * diameter:.0f} mm diameter): "
                    "a part of one is missing on the other")
        return None


def save_checkpoint(path: Path, payload: dict) -> None:
    """torch.save to a temporary file in the same folder, fsync, then rename over ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        torch.save({"format": FORMAT, "version": rotsim_version(), **payload}, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_torch_file(path: str | Path, flag: str = "--checkpoint") -> dict:
    """The dict a file of ours holds (tensors on the CPU, ``weights_only=True``);
    CheckpointError naming ``flag`` and the file when it is missing or not readable
    (truncated, damaged, another program's)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{flag} {path}: no such file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(f"{flag} {path}: not a readable checkpoint, truncated or "
                              f"damaged ({exc.__class__.__name__})") from exc
    if not isinstance(payload, dict):
        raise CheckpointError(f"{flag} {path}: not a rotsim checkpoint")
    return payload


def load_checkpoint(path: str | Path) -> dict:
    """The checkpoint's dict (tensors on the CPU); CheckpointError when it is not one of ours."""
    ckpt = read_torch_file(path)
    if ckpt.get("format") != FORMAT:
        raise CheckpointError(f"--checkpoint {path}: not a rotsim checkpoint (expected "
                              f"format {FORMAT})")
    return ckpt
