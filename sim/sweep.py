"""Occlusion sweeps: one sim-generate dataset per occlusion level, and ``sweep.json``.

Layout: ``DIR/O_0.30/`` (a normal dataset generated with ``--occlusion 0.275:0.325``) for each
level, and ``DIR/sweep.json``:

    {"schema": "rotsim.sweep/1", "tolerance": 0.025, "command": [...],
     "levels": [{"level": 0.3, "dir": "O_0.30", "occlusion": [0.275, 0.325],
                 "frames": 500, "status": "complete", "achieved": {...}}, ...]}

``achieved`` summarises the targets' occlusion as stored: n, mean, min, max and the fraction
within the tolerance of the level.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sim.shards import open_shard, temporary_path

SCHEMA = "rotsim.sweep/1"


def level_dir(level: float) -> str:
    return f"O_{level:.2f}"


def level_band(level: float, tolerance: float) -> tuple[float, float]:
    return max(0.0, level - tolerance), min(1.0, level + tolerance)


def target_occlusion(dataset: Path) -> np.ndarray:
    """(n,) stored occlusion of every target instance of a dataset."""
    values = []
    for path in sorted(dataset.glob("shard-*.h5")):
        with open_shard(path) as h5:
            t = h5["instances"]
            values.append(t["occlusion"][:][t["is_target"][:]])
    return np.concatenate(values) if values else np.zeros(0)


def achieved(dataset: Path, level: float, tolerance: float) -> dict:
    o = target_occlusion(dataset)
    if len(o) == 0:
        return {"n": 0}
    return {"n": int(len(o)), "mean": float(o.mean()), "min": float(o.min()),
            "max": float(o.max()),
            "within_tolerance": float(np.mean(np.abs(o - level) <= tolerance + 1e-6))}


def write_sweep(root: Path, sweep: dict) -> None:
    root.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(root / "sweep.json")
    tmp.write_text(json.dumps(sweep, indent=1))
    os.replace(tmp, root / "sweep.json")


def read_sweep(root: Path) -> dict:
    return json.loads((root / "sweep.json").read_text())


def sweep_table(sweep: dict) -> str:
    """Markdown: per level, the targets' achieved occlusion."""
    lines = ["| level | targets | mean O | min | max | within tolerance |",
             "|---|---|---|---|---|---|"]
    for e in sweep["levels"]:
        a = e.get("achieved", {"n": 0})
        if a["n"] == 0:
            lines.append(f"| {e['level']:.2f} | 0 | - | - | - | - |")
            continue
        lines.append(f"| {e['level']:.2f} | {a['n']} | {a['mean']:.3f} | {a['min']:.3f} | "
                     f"{a['max']:.3f} | {a['within_tolerance']:.1%} |")
    return "\n".join(lines)
