"""Occlusion sweeps: one sim-generate dataset per occlusion level, and ``sweep.json``.

Layout: ``DIR/O_0.30/`` (a normal dataset generated with ``--occlusion 0.275:0.325``) for each
level, and ``DIR/sweep.json``:

    {"schema": "rotsim.sweep/1", "tolerance": 0.025, "command": [...],
     "levels": [{"level": 0.3, "dir": "O_0.30", "occlusion": [0.275, 0.325],
                 "frames": 500, "status": "complete", "achieved": {...}}, ...]}

``achieved`` summarises the targets' occlusion as stored: n, mean, min, max, the fraction
within the tolerance of the level, the fraction below its band, and ``occluders``: how many
targets' frames reached the level with no occluder, a resting one or a floating one.

``occluder`` is the placement mode a level was generated with. By default a sweep uses resting
occluders only (no change in scene statistics beyond the occlusion); a level above 0 where more
than ``FALLBACK_OUTSIDE`` of the targets miss the band (resting occluders cannot reach it) is
generated again with ``auto`` (resting first, floating when they fail), the resting attempt kept
beside it in ``O_L.LL-resting``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sim.shards import open_shard, temporary_path

SCHEMA = "rotsim.sweep/1"
OCCLUDERS = ("none", "resting", "floating")
#: fraction of a resting level's targets outside its band above which it falls back to auto
FALLBACK_OUTSIDE = 0.1


def level_dir(level: float) -> str:
    return f"O_{level:.2f}"


def level_band(level: float, tolerance: float) -> tuple[float, float]:
    return max(0.0, level - tolerance), min(1.0, level + tolerance)


def frame_occluders(table: dict[str, np.ndarray]) -> dict[int, str]:
    """frame -> ``none``, ``resting`` or ``floating``: the occluder occlusion control placed
    for the frame (instance columns ``placed_occluder``, ``floating_occluder``); empty when the
    dataset does not record them."""
    if "placed_occluder" not in table:
        return {}
    out = {int(f): "none" for f in table["frame"]}
    for r in np.flatnonzero(table["placed_occluder"]):
        out[int(table["frame"][r])] = "floating" if table["floating_occluder"][r] else "resting"
    return out


def target_occlusion(dataset: Path, with_occluders: bool = False):
    """(n,) stored occlusion of every target instance of a dataset; with ``with_occluders``
    also the (n,) occluder of each target's frame ("" when not recorded)."""
    values, modes = [], []
    for path in sorted(dataset.glob("shard-*.h5")):
        with open_shard(path) as h5:
            t = {k: h5["instances"][k][:] for k in h5["instances"] if k != "points"}
        target = t["is_target"]
        values.append(t["occlusion"][target])
        occluders = frame_occluders(t)
        modes += [occluders.get(int(f), "") for f in t["frame"][target]]
    o = np.concatenate(values) if values else np.zeros(0)
    return (o, np.array(modes, dtype=object)) if with_occluders else o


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


def needs_fallback(achieved_resting: dict, level: float, tolerance: float) -> bool:
    """Whether a level generated with resting occluders left too many targets outside its band
    (where no resting placement reached it, the controller keeps its closest view, above or
    below the band). A band from 0 never needs an occluder."""
    return (achieved_resting["n"] > 0 and level_band(level, tolerance)[0] > 0
            and 1.0 - achieved_resting["within_tolerance"] > FALLBACK_OUTSIDE)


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
