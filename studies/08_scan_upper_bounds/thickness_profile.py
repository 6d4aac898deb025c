"""The shape of an elongated object along its length, for a registered scan and its built-in:
the thickness (the extent along z, 2nd to 98th percentile of surface points, mm) and the
centreline's y (the mean y of the points, mm: the curve of a banana) in ten equal slices along
x, and the thickness in 5 mm steps in from each end. Where the two profiles differ says which
cues a network trained on the built-in finds the other way round on the scan (the banana:
studies/08_scan_upper_bounds/README.md).

    .venv/bin/python -m studies.08_scan_upper_bounds.thickness_profile \
        data/scans/banana/011_banana --object banana
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh

from sim.assets import AssetError, builtin_asset, load_catalog

SAMPLES = 80_000
END_STEP = 0.005  # metres
END_STEPS = 6


def thickness(points: np.ndarray, lo: float, hi: float) -> float:
    """z extent (2nd to 98th percentile, mm) of the (P, 3) points with lo <= x < hi; NaN for
    none."""
    z = points[(points[:, 0] >= lo) & (points[:, 0] < hi), 2]
    return 1000 * float(np.percentile(z, 98) - np.percentile(z, 2)) if len(z) else np.nan


def centreline_y(points: np.ndarray, lo: float, hi: float) -> float:
    """Mean y (mm) of the (P, 3) points with lo <= x < hi; NaN for none."""
    y = points[(points[:, 0] >= lo) & (points[:, 0] < hi), 1]
    return 1000 * float(y.mean()) if len(y) else np.nan


def profiles(points: np.ndarray) -> dict[str, list[float]]:
    """Thickness and centreline y (mm) in ten slices along x ("slices", "centreline", -x to
    +x), and thickness in 5 mm steps in from each end ("-x end", "+x end") of the (P, 3)
    surface points (metres)."""
    x0, x1 = points[:, 0].min(), points[:, 0].max()
    edges = np.linspace(x0, x1 + 1e-9, 11)
    steps = END_STEP * np.arange(END_STEPS + 1)
    return {"slices": [thickness(points, a, b) for a, b in zip(edges, edges[1:])],
            "centreline": [centreline_y(points, a, b) for a, b in zip(edges, edges[1:])],
            "-x end": [thickness(points, x0 + a, x0 + b) for a, b in zip(steps, steps[1:])],
            "+x end": [thickness(points, x1 - b, x1 - a + 1e-9)
                       for a, b in zip(steps, steps[1:])]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", type=Path, help="a registered model folder (sim-assets register)")
    p.add_argument("--object", required=True)
    args = p.parse_args(argv)
    try:
        catalog = load_catalog(args.folder.parent)
        scan = catalog.get(args.object)
        builtin = builtin_asset(catalog.builtin_of(scan.name))
    except (AssetError, OSError) as exc:
        print(f"thickness_profile: {exc}", file=sys.stderr)
        return 2
    print(f"{scan.name} along x (mm): the built-in and the registered scan ({args.folder})\n")
    of = {name: profiles(np.asarray(trimesh.sample.sample_surface(a.mesh, SAMPLES, seed=0)[0]))
          for name, a in (("built-in", builtin), ("scan", scan))}
    for part, header in (("slices", "thickness, tenths of the length, -x to +x"),
                         ("centreline", "centreline y, tenths of the length"),
                         ("-x end", "5 mm steps in from the -x end"),
                         ("+x end", "5 mm steps in from the +x end")):
        columns = END_STEPS if part.endswith("end") else 10
        print(f"| {header} |" + " |" * columns)
        print("|---" * (1 + columns) + "|")
        for name, profile in of.items():
            print(f"| {name} | " + " | ".join(f"{v:.1f}" for v in profile[part]) + " |")
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
