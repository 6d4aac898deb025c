"""The test object as BOP's pose errors see it: the vertices MSSD and MSPD are taken over, the
diameter the thresholds are fractions of, the symmetry transformations, and the mesh VSD
renders.

As the BOP toolkit's ``eval_calc_errors.py``: a BOP dataset's evaluation models
(``models_eval/`` when the dataset has it, else ``models/``), their PLY vertices, and their
``models_info.json`` entry (diameter, ``symmetries_discrete``, ``symmetries_continuous``; mm
turned into metres). Our own objects (synthetic data, YCB-Video) get the entry
``sim-export --format bop`` writes for them: the diameter as the largest distance between the
mesh's vertices, the symmetries about the origin.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.distance import pdist

from eval.bop_errors import symmetry_transformations
from learn.data import DataError
from sim.assets import Asset
from sim.assets.loader import read_models_info


@dataclass(frozen=True)
class BOPObject:
    """obj_id: the object's id in BOP results (our class id); vertices (V, 3) object frame,
    metres; diameter (m); symmetries: R (S, 3, 3) and t (S, 3) metres, identity first; mesh:
    what VSD renders (metres)."""

    obj_id: int
    vertices: np.ndarray
    diameter: float
    symmetries: tuple[np.ndarray, np.ndarray]
    mesh: trimesh.Trimesh

    @classmethod
    def of_asset(cls, asset: Asset) -> BOPObject:
        """One of our objects, with the models_info entry sim-export writes for it."""
        vertices = np.asarray(asset.mesh.vertices, float)
        hull = np.asarray(asset.mesh.convex_hull.vertices, float)
        return cls(asset.class_id, vertices, float(pdist(hull).max()),
                   symmetry_transformations(asset.symmetry.to_bop(), length_scale=1.0),
                   asset.mesh)

    @classmethod
    def of_bop(cls, root: str | Path, asset: Asset) -> BOPObject:
        """The evaluation model of object ``asset.class_id`` of a BOP dataset ``root``;
        ``asset`` (its ``models/`` mesh) is what VSD renders."""
        folder = Path(root) / "models_eval"
        folder = folder if folder.is_dir() else Path(root) / "models"
        info = read_models_info(folder).get(str(asset.class_id))
        if info is None or "diameter" not in info:
            raise DataError(f"{folder}/models_info.json: no diameter for object "
                            f"{asset.class_id}")
        ply = folder / f"obj_{asset.class_id:06d}.ply"
        try:
            vertices = np.asarray(trimesh.load(ply, force="mesh", process=False).vertices,
                                  float) * 1e-3
        except (OSError, ValueError) as exc:
            raise DataError(f"{ply}: cannot read its vertices ({exc})") from None
        return cls(asset.class_id, vertices, float(info["diameter"]) * 1e-3,
                   symmetry_transformations(info), asset.mesh)
