"""Symmetry declarations of the 21 YCB-Video objects, in the YCB-Video model frames.

The original YCB-Video models keep the frame of the YCB scans (z up as the object stood on the
scanner's turntable), centred near the object. The BOP release of YCB-V moved each model by a
translation only (its models are the original points in mm plus a per-object offset, as
CosyPose's ``models_bop-compat`` conversion shows), so the rotation part of a symmetry is the
same in both releases; the rotations here act about the model's surface centroid.

Each declaration names the rotations that leave the object's *shape* unchanged (the network
sees XYZ only): a continuous axis for solids of revolution (cans, bowl, marker) and the half or
quarter turns of boxes, the wood block, the foam brick and the spring clamps. A declared axis is
refined to the model's nearest principal axis when that axis is well defined (its variance
differs from the others') and within ``SNAP_DEG`` of it, since scans are not exactly aligned
with their frame. ``sim.assets.loader`` then checks the result against the mesh being loaded
and drops a symmetry that does not hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from sim.assets.asset import Symmetry
from sim.assets.symmetry import close_group, rotation_about

AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]),
        "z": np.array([0.0, 0.0, 1.0])}
SNAP_DEG = 30.0
#: Principal variances closer than this (relative) make their axes ill defined.
DISTINCT_VARIANCE = 0.15


@dataclass(frozen=True)
class Declared:
    """A declared symmetry: ``turns`` are (axis, n) generators (rotation by 360/n degrees about
    a model axis ``x``, ``y`` or ``z``), ``continuous`` an axis of free rotation or None."""

    turns: tuple[tuple[str, int], ...] = ()
    continuous: str | None = None

    def resolve(self, mesh: trimesh.Trimesh) -> Symmetry:
        """The declared group with its axes refined to ``mesh``'s principal axes."""
        names = sorted({a for a, _ in self.turns} | ({self.continuous} - {None}))
        axes = refined_axes(mesh, names)
        generators = [rotation_about(axes[a], 2 * np.pi / n) for a, n in self.turns]
        axis = None if self.continuous is None else axes[self.continuous]
        return Symmetry(close_group(generators), axis)


_CYLINDER_Z = Declared(continuous="z")
_BOX = Declared(turns=(("x", 2), ("y", 2), ("z", 2)))
_NONE = Declared()

#: Object name -> declared symmetry in its YCB-Video model frame.
YCBV_SYMMETRIES: dict[str, Declared] = {
    "002_master_chef_can": _CYLINDER_Z,  # lid and base differ: no end flip (as BOP)
    "003_cracker_box": _BOX,
    "004_sugar_box": _BOX,
    "005_tomato_soup_can": _CYLINDER_Z,
    "006_mustard_bottle": _NONE,
    "007_tuna_fish_can": _CYLINDER_Z,
    "008_pudding_box": _BOX,
    "009_gelatin_box": _BOX,
    "010_potted_meat_can": Declared(turns=(("z", 2),)),  # key and lid on top: half turn only
    "011_banana": _NONE,
    "019_pitcher_base": _NONE,
    "021_bleach_cleanser": _NONE,
    "024_bowl": _CYLINDER_Z,
    "025_mug": _NONE,  # the handle breaks the symmetry of revolution
    "035_power_drill": _NONE,
    "036_wood_block": Declared(turns=(("z", 4), ("x", 2))),  # 8.5 x 8.5 x 20 cm, long axis z
    "037_scissors": _NONE,
    "040_large_marker": Declared(continuous="y"),  # lies along y in its model frame
    "051_large_clamp": Declared(turns=(("x", 2),)),  # flat in x-y, jaws to handle along x
    "052_extra_large_clamp": Declared(turns=(("x", 2),)),
    "061_foam_brick": _BOX,
}


def refined_axes(mesh: trimesh.Trimesh, names: list[str]) -> dict[str, np.ndarray]:
    """Model axes ``names`` (``x``, ``y``, ``z``), each replaced by the nearest well-defined
    principal axis of the surface within SNAP_DEG; the others made orthogonal to the rest."""
    points = trimesh.sample.sample_surface(mesh, 20_000, seed=0)[0]
    variances, vectors = np.linalg.eigh(np.cov(points.T))
    spread = np.abs(variances[:, None] - variances[None, :]) / variances.max()
    np.fill_diagonal(spread, np.inf)
    distinct = spread.min(axis=1) > DISTINCT_VARIANCE
    snapped: dict[str, np.ndarray] = {}
    for name in names:
        dots = vectors.T @ AXES[name]
        best = int(np.argmax(np.abs(dots) * distinct))
        if distinct[best] and abs(dots[best]) >= np.cos(np.deg2rad(SNAP_DEG)):
            snapped[name] = np.sign(dots[best]) * vectors[:, best]
    out = dict(snapped)
    for name in names:  # Gram-Schmidt against the axes fixed so far
        if name not in snapped:
            v = AXES[name].copy()
            for u in out.values():
                v -= (v @ u) * u
            out[name] = v / np.linalg.norm(v)
    return out
