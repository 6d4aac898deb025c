"""A sweep's index, ``sweep.json``: its one writer and its one reader, and its summary table.

A sweep (sim/generate/sweep.py) is one sim-generate dataset per occlusion level.

Layout: ``DIR/O_0.30/`` (a normal dataset generated with ``--occlusion 0.275:0.325``) for each
level, and ``DIR/sweep.json``:

    {"schema": "rotsim.sweep/1", "tolerance": 0.025, "command": [...],
     "levels": [{"level": 0.3, "dir": "O_0.30", "occlusion": [0.275, 0.325],
                 "frames": 500, "status": "complete", "achieved": {...}}, ...]}

``achieved`` summarises the targets' occlusion as stored: n, mean, min, max, the fraction
within the tolerance of the level, the fraction below its band, and ``occluders``: how many
targets' frames reached the level with no occluder, a resting one or a floating one.

``occluder`` is the placement mode a level was generated with (resting, or auto where resting
occluders could not reach it: sim/generate/sweep.py).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sim.dataset.instances import OCCLUDERS, target_occlusion
from sim.dataset.shards import temporary_path

SCHEMA = "rotsim.sweep/1"


def level_dir(level: float) -> str:
    return f"O_{level:.2f}"


def level_band(level: float, tolerance: float) -> tuple[float, float]:
    return max(0.0, level - tolerance), min(1.0, level + tolerance)


def achieved(dataset: Path, level: float, tolerance: float) -> dict:
    o, modes = target_occlusion(dataset, with_occluders=True)
    if len(o) == 0:
        return {"n": 0}
    lo, _ = level_band(level, tolerance)
    return {"n": int(len(o)), "mean": float(o.mean()), "min": float(o.min()),
            "max": float(o.max()),
            "within_tolerance": float(np.mean(np.abs(o - level) <= tolerance + 1e-6)),
            "below_band": float(np.mean(o < lo - 1e-6)),
            "occluders": {m: int(np.count_nonzero(modes == m)) for m in OCCLUDERS}}


def write_sweep(root: Path, sweep: dict) -> None:
    root.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(root / "sweep.json")
    tmp.write_text(json.dumps(sweep, indent=1))
    os.replace(tmp, root / "sweep.json")


def read_sweep(root: Path) -> dict:
    return json.loads((root / "sweep.json").read_text())


def sweep_table(sweep: dict) -> str:
    """Markdown: per level, the occluder mode it was generated with, the targets' achieved
    occlusion, and how many targets' frames used no, a resting or a floating occluder."""
    lines = ["| level | targets | mean O | min | max | within tolerance | below band | "
             "occluder mode | no occluder | resting | floating |", "|---" * 11 + "|"]
    for e in sweep["levels"]:
        a = e.get("achieved", {"n": 0})
        mode = e.get("occluder", "-")
        if a["n"] == 0:
            lines.append(f"| {e['level']:.2f} | 0 |" + " - |" * 5 + f" {mode} |" + " - |" * 3)
            continue
        counts = a.get("occluders", {})
        below = f"{a['below_band']:.1%}" if "below_band" in a else "-"
        lines.append(f"| {e['level']:.2f} | {a['n']} | {a['mean']:.3f} | {a['min']:.3f} | "
                     f"{a['max']:.3f} | {a['within_tolerance']:.1%} | {below} | {mode} | "
                     + " | ".join(str(counts.get(m, "-")) for m in OCCLUDERS) + " |")
    return "\n".join(lines)
