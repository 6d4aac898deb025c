"""Occlusion sweeps: one sim-generate dataset per occlusion level, indexed by ``sweep.json``
(its layout: sim/dataset/sweep_file.py).

By default a sweep uses resting occluders only (no change in scene statistics beyond the
occlusion); a level above 0 where more than ``FALLBACK_OUTSIDE`` of the targets miss the band
(resting occluders cannot reach it) is generated again with ``auto`` (resting first, floating
when they fail), the resting attempt kept beside it in ``O_L.LL-resting``.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from sim.control.request import OccluderMode
from sim.core.errors import ConfigError
from sim.dataset.sweep_file import (
    SCHEMA,
    achieved,
    level_band,
    level_dir,
    read_sweep,
    write_sweep,
)
from sim.generate.config import GenerateConfig

#: fraction of a resting level's targets outside its band above which it falls back to auto
FALLBACK_OUTSIDE = 0.1


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: the generator's config for every level (its ``occlusion``, ``occluder``,
    ``frames`` and ``out`` are set per level), the levels in [0, 1], the frames of each,
    |O - level| allowed, and the occluder mode (None: resting with the auto fallback)."""

    base: GenerateConfig
    levels: tuple[float, ...]
    frames_per_level: int
    tolerance: float
    out: Path
    occluder: OccluderMode | None = None

    def level_config(self, level: float, occluder: OccluderMode,
                     folder: Path | None = None) -> GenerateConfig:
        """The generator's config of one level, written to ``folder`` (default its own)."""
        return replace(self.base, occlusion=level_band(level, self.tolerance),
                       occluder=occluder, frames=self.frames_per_level,
                       out=str(folder or self.out / level_dir(level)))


def needs_fallback(achieved_resting: dict, level: float, tolerance: float) -> bool:
    """Whether a level generated with resting occluders left too many targets outside its band
    (where no resting placement reached it, the controller keeps its closest view, above or
    below the band). A band from 0 never needs an occluder."""
    return (achieved_resting["n"] > 0 and level_band(level, tolerance)[0] > 0
            and 1.0 - achieved_resting["within_tolerance"] > FALLBACK_OUTSIDE)


GenerateLevel = Callable[[GenerateConfig], None]


def run_sweep(sweep: SweepConfig, command: list[str], generate: GenerateLevel) -> dict:
    """Generate every level with ``generate(config)`` (the driver's run, with a progress bar)
    and keep ``sweep.json`` current after each; returns its content. A rerun resumes: each
    level keeps the occluder mode it was made with. Raises ConfigError for a folder that holds
    a sweep of another tolerance."""
    root = sweep.out
    previous = read_sweep(root) if (root / "sweep.json").exists() else None
    if previous is not None and previous.get("tolerance") != sweep.tolerance:
        raise ConfigError(f"--out {root}: an existing sweep with tolerance "
                          f"{previous.get('tolerance')}; use another folder")
    index = {"schema": SCHEMA, "tolerance": sweep.tolerance, "command": command,
             "levels": [{"level": v, "dir": level_dir(v),
                         "occlusion": list(level_band(v, sweep.tolerance)),
                         "frames": sweep.frames_per_level, "status": "pending"}
                        for v in sweep.levels]}
    write_sweep(root, index)
    chosen = {e["level"]: e.get("occluder") for e in (previous or {}).get("levels", [])}
    for entry in index["levels"]:
        level, folder = entry["level"], root / entry["dir"]
        mode = sweep.occluder or chosen.get(level) or "resting"
        _generate_level(sweep, entry, mode, generate)
        if sweep.occluder is None and mode == "resting" and needs_fallback(
                achieved(folder, level, sweep.tolerance), level, sweep.tolerance):
            kept = root / f"{entry['dir']}-resting"
            tqdm.write(f"sim-sweep: level {level:.2f}: resting occluders left too many "
                       f"targets outside the band; again with --occluder auto (kept {kept})")
            if kept.exists():
                shutil.rmtree(kept)
            os.replace(folder, kept)
            mode = "auto"
            _generate_level(sweep, entry, mode, generate)
        entry.update(status="complete", occluder=mode,
                     achieved=achieved(folder, level, sweep.tolerance))
        write_sweep(root, index)
    return index


def _generate_level(sweep: SweepConfig, entry: dict, occluder: OccluderMode,
                    generate: GenerateLevel) -> None:
    lo, hi = entry["occlusion"]
    config = sweep.level_config(entry["level"], occluder)
    tqdm.write(f"sim-sweep: level {entry['level']:.2f} (O in [{lo:.3f}, {hi:.3f}], occluder "
               f"{occluder}) -> {config.out}")
    generate(config)
