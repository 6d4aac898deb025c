"""Record the built-in objects' shapes as this install's manifold3d builds them, for
tests/sim/assets/test_shapes_builtin.py: per object its volume and area, and 200 surface points; the
drill's 2,620 model points whole (what a checkpoint stores as its object identity).

    .venv/bin/python scripts/record_builtin_shapes.py     # writes tests/data/builtin_shapes/
                                                          # manifold3d-<version>.npz

Run it under each supported major of manifold3d, e.g. in a venv built from requirements.lock
with another manifold3d installed over it (``pip install --no-deps manifold3d==3.5.5``,
``PYTHONPATH=.``): the tests compare the build at hand with every recorded one.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import numpy as np
import trimesh

from sim.assets import load_catalog

OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "builtin_shapes"
SURFACE_POINTS = 200


def main() -> None:
    catalog = load_catalog(None)
    record: dict[str, np.ndarray] = {}
    for name in catalog.names:
        asset = catalog.get(name)
        points, _ = trimesh.sample.sample_surface(asset.mesh, SURFACE_POINTS, seed=0)
        record[f"{name}/volume_m3"] = np.float64(asset.mesh.volume)
        record[f"{name}/area_m2"] = np.float64(asset.mesh.area)
        record[f"{name}/surface_points"] = points.astype(np.float32)
    record["035_power_drill/model_points"] = catalog.get("drill").model_points.astype(
        np.float32)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"manifold3d-{metadata.version('manifold3d')}.npz"
    np.savez_compressed(path, **record)
    print(f"{path}: {len(catalog.names)} objects")


if __name__ == "__main__":
    main()
