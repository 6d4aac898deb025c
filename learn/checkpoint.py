"""Checkpoints: written atomically, loaded with ``weights_only=True``, carrying the identity of
the object frame they were trained in (so eval can refuse test data in another frame)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import torch

FORMAT = "rotsim.checkpoint/1"
#: Two models are in the same object frame when their points agree within this (metres): text
#: round trips (points.xyz) and float32 storage change the bytes, not the geometry.
SAME_POINTS_M = 1e-5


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
    points: the model points themselves ((N, 3) float32 metres; a tensor in checkpoints),
    which decide ``same_frame`` (checkpoints written before they were stored have None)."""

    name: str
    class_id: int
    asset_source: str
    points_hash: str
    symmetry: dict
    points: np.ndarray | torch.Tensor | None = field(default=None, compare=False, repr=False)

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
                   asset.symmetry.to_json(), np.asarray(asset.model_points, np.float32))

    def same_frame(self, other: ObjectIdentity) -> bool:
        """Whether both describe the same geometry in the same frame: the same number of
        points, every point of each within SAME_POINTS_M of a point of the other (in any
        order). Without points on either side, the points hashes decide."""
        if self.points is None or other.points is None:
            return self.points_hash == other.points_hash
        a, b = (np.asarray(p, np.float64).reshape(-1, 3) for p in (self.points, other.points))
        if len(a) != len(b):
            return False
        from scipy.spatial import cKDTree

        return bool(cKDTree(b).query(a)[0].max() <= SAME_POINTS_M
                    and cKDTree(a).query(b)[0].max() <= SAME_POINTS_M)


def save_checkpoint(path: Path, payload: dict) -> None:
    """torch.save to a temporary file in the same folder, fsync, then rename over ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        torch.save({"format": FORMAT, "version": rotsim_version(), **payload}, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict:
    """The checkpoint's dict (tensors on the CPU); CheckpointError when it is not one of ours."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"--checkpoint {path}: no such file")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(f"--checkpoint {path}: not a readable checkpoint "
                              f"({exc.__class__.__name__})") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(f"--checkpoint {path}: not a rotsim checkpoint (expected "
                              f"format {FORMAT})")
    return ckpt
