"""A benchmark's three jobs: publish it (generate its parts with physics, ship their scene
files and expectations), render it (replay the shipped scene files), check a rendered folder.

A rendered benchmark is ``DIR/OBJECT/PART/`` (a sim-generate dataset each) and, per object,
``DIR/OBJECT/bench.json``, which eval-run reads as one test set whose groups are the parts:

    {"benchmark": "rotsim-occ-v1", "digest": "...", "object": "035_power_drill",
     "parts": [{"name": "natural-random", "dir": "natural-random", "level": null}, ...]}
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from tqdm import tqdm

from sim.bench.definition import Benchmark, BenchmarkPart
from sim.bench.expected import (
    Difference,
    first_difference,
    frame_expectations,
    read_expected,
    write_expected,
)
from sim.core.errors import ConfigError
from sim.dataset.scene_file import FILE_NAME
from sim.generate.config import GenerateConfig
from sim.generate.driver import Plan, run

INDEX = "bench.json"


def _run_all(jobs: list[tuple[BenchmarkPart, GenerateConfig]], command: list[str],
             desc: str) -> None:
    """Generate each job's dataset (resuming what is complete) under one progress bar."""
    bar = tqdm(total=sum(c.frames for _, c in jobs), unit="frame", desc=desc, smoothing=0.05)
    try:
        for part, config in jobs:
            bar.set_postfix_str(part.key, refresh=False)

            def kept(plan: Plan, config: GenerateConfig = config) -> None:
                bar.update(sum(config.shard_frames(k) for k in plan.kept))

            run(config, command, on_frames=bar.update, on_plan=kept)
    finally:
        bar.close()


def publish(bench: Benchmark, work: Path, parts: list[BenchmarkPart], workers: int = 0
            ) -> Path:
    """Generate ``parts`` into ``work`` with physics, copy their scene files into the package
    folder and write expected.json for every part whose scene file is there now."""
    jobs = [(p, p.config(work / p.key, workers)) for p in parts]
    _run_all(jobs, ["sim-bench", bench.name, "--publish", str(work)], f"{bench.name} publish")
    for part, config in jobs:
        target = bench.scene_file(part)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(config.out) / FILE_NAME, target)
    expected_path = bench.folder / "expected.json"
    published = read_expected(expected_path)[1] if expected_path.exists() else {}
    published.update({p.key: frame_expectations(work / p.key) for p in parts})
    shipped = {p.key: published[p.key] for p in bench.parts if p.key in published}
    if len(shipped) == len(bench.parts):
        return write_expected(expected_path, bench.name, bench.digest(), shipped)
    return write_expected(expected_path, bench.name, "incomplete", shipped)


def render(bench: Benchmark, out: Path, parts: list[BenchmarkPart], workers: int = 0) -> None:
    """Replay the shipped scene files of ``parts`` into ``out`` (resumable), and write each
    object's bench.json."""
    from sim.generate.replay import replay_config

    jobs = [(p, replay_config(bench.scene_file(p), out / p.key, workers)) for p in parts]
    _run_all(jobs, ["sim-bench", bench.name, "--out", str(out)], bench.name)
    digest = bench.digest()
    for obj in dict.fromkeys(p.object for p in parts):
        index = {"benchmark": bench.name, "digest": digest, "object": obj,
                 "parts": [{"name": p.name, "dir": p.name, "level": p.level}
                           for p in bench.parts if p.object == obj]}
        (out / obj / INDEX).write_text(json.dumps(index, indent=1) + "\n")


def check(bench: Benchmark, rendered: Path, parts: list[BenchmarkPart]) -> Difference | None:
    """The first frame of ``rendered`` (a folder of ``render``) that differs from the
    published poses and O, or a part it lacks; None when all agree."""
    digest, published = read_expected(bench.folder / "expected.json")
    if digest != bench.digest():
        raise ConfigError(f"{bench.folder / 'expected.json'}: published for the scene files "
                          f"{digest}, but the installed ones are {bench.digest()} (a damaged "
                          "install: reinstall rotsim)")
    for part in parts:
        folder = rendered / part.key
        if not (folder / "manifest.json").exists():
            return Difference(part.key, 0, f"not rendered (no {folder}/manifest.json)")
        diff = first_difference(part.key, published[part.key], frame_expectations(folder))
        if diff is not None:
            return diff
    return None
