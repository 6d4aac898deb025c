"""Where a registered scan differs from its built-in: the registered model's surface points
coloured by their distance to the built-in's surface, in three views, and a table of that
distance by region (the built-in's bounding box cut in thirds along each axis).

    .venv/bin/python -m studies.08_scan_upper_bounds.plot_registration \\
        data/scans/drill/035_power_drill \\
        --object drill --out docs/img/registration_drill.png

Prints the Markdown table and writes the PNG (and ``--json``, default beside the PNG).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from sim.assets import AssetError, builtin_asset, load_catalog  # noqa: E402
from sim.core.geometry import surface_distance  # noqa: E402

SAMPLES = 6000


def region_table(points: np.ndarray, dist: np.ndarray, lo: np.ndarray, hi: np.ndarray
                 ) -> list[dict]:
    """Mean, 90th percentile and share of the points over 5 mm, per third of each axis."""
    rows = []
    for axis, name in enumerate("xyz"):
        edges = np.linspace(lo[axis], hi[axis], 4)
        for k in range(3):
            sel = (points[:, axis] >= edges[k]) & (points[:, axis] <= edges[k + 1])
            if sel.any():
                d = dist[sel]
                rows.append({"axis": name, "third": k + 1, "from_mm": 1000 * edges[k],
                             "to_mm": 1000 * edges[k + 1], "points": int(sel.sum()),
                             "mean_mm": 1000 * float(d.mean()),
                             "p90_mm": 1000 * float(np.percentile(d, 90)),
                             "over_5mm": float((d > 0.005).mean())})
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", type=Path, help="a registered model folder (sim-assets register)")
    p.add_argument("--object", required=True)
    p.add_argument("--out", type=Path, required=True, help="the PNG")
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    try:
        catalog = load_catalog(args.folder.parent)
        scan = catalog.get(args.object)
        builtin = builtin_asset(catalog.builtin_of(scan.name))
    except AssetError as exc:
        print(f"plot_registration: {exc}", file=sys.stderr)
        return 2
    points, _ = trimesh.sample.sample_surface(scan.mesh, SAMPLES, seed=0)
    points = np.asarray(points)
    dist = surface_distance(builtin.mesh.vertices, builtin.mesh.faces, points)
    lo, hi = builtin.mesh.bounds
    rows = region_table(points, dist, lo, hi)
    print("| axis | third (mm, built-in frame) | points | mean (mm) | 90 % (mm) | over 5 mm |\n"
          "|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['axis']} | {r['from_mm']:.0f} to {r['to_mm']:.0f} | {r['points']} "
              f"| {r['mean_mm']:.1f} | {r['p90_mm']:.1f} | {100 * r['over_5mm']:.0f} % |")
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), constrained_layout=True)
    mm = 1000 * dist
    ref, _ = trimesh.sample.sample_surface(builtin.mesh, SAMPLES, seed=1)
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        ax.scatter(1000 * ref[:, i], 1000 * ref[:, j], s=1, c="0.85", label="built-in")
        order = np.argsort(mm)
        sc = ax.scatter(1000 * points[order, i], 1000 * points[order, j], s=2, c=mm[order],
                        cmap="viridis", vmin=0, vmax=max(10.0, np.percentile(mm, 99)))
        ax.set_xlabel(f"{'xyz'[i]} (mm)")
        ax.set_ylabel(f"{'xyz'[j]} (mm)")
        ax.set_aspect("equal")
    axes[0].legend(loc="upper right", markerscale=6, fontsize=8)
    fig.colorbar(sc, ax=axes, label="scan point to built-in surface (mm)", shrink=0.8)
    fig.suptitle(f"{scan.name}: the registered scan against the built-in (mean "
                 f"{mm.mean():.1f} mm, 90 % {np.percentile(mm, 90):.1f} mm)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    out_json = args.json or args.out.with_suffix(".json")
    out_json.write_text(json.dumps({"object": scan.name, "samples": SAMPLES,
                                    "mean_mm": float(mm.mean()), "regions": rows}, indent=1))
    print(f"wrote {args.out} and {out_json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
