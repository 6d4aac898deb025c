"""Named, versioned benchmarks: what each holds, and where its published files are.

A benchmark is a fixed set of parts, each one sim-generate dataset of one target object, made
once with physics (``sim-bench NAME --publish WORK``) and shipped as its scene file
(sim/dataset/scene_file.py) in ``sim/bench/NAME/OBJECT/PART.jsonl.gz``, beside
``sim/bench/NAME/expected.json``: every frame's pose digest and target O as published
(sim/bench/expected.py). Rendering it (``sim-bench NAME --out DIR``) replays those scenes, so
it is the same test set on any machine; its digest (``digest``) names it in results.

``rotsim-occ-v1``, for each of Table 1's four objects (drill, pitcher, banana, clamp), 600
frames of YCB-Video's two cameras (each scene one of them):

- ``natural-random``, ``natural-table``, ``natural-bin``: natural clutter (3 to 8 distractors)
  on each support option, 100 frames each;
- ``O_0.00`` ... ``O_0.90``: controlled occlusion at each level (its band +-0.025) with resting
  occluders only, 30 frames each.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from sim.core.errors import ConfigError
from sim.generate.config import GenerateConfig

ROOT = Path(__file__).parent
TOLERANCE = 0.025  # half width of a controlled level's band


@dataclass(frozen=True)
class BenchmarkPart:
    """One dataset of a benchmark: its object (a catalogue name), its folder name, the level
    it controls (None: natural clutter) and the generator options that made it."""

    object: str
    name: str
    level: float | None
    options: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        """``object/name``: the part's path inside the benchmark."""
        return f"{self.object}/{self.name}"

    def config(self, out: str | Path, workers: int = 0) -> GenerateConfig:
        """The config that made the part (``--publish``)."""
        return GenerateConfig(objects=(self.object,), out=str(out), workers=workers,
                              **self.options)


@dataclass(frozen=True)
class Benchmark:
    """A named set of parts; its files are shipped in ``root / name``."""

    name: str
    parts: tuple[BenchmarkPart, ...]
    root: Path = ROOT

    @property
    def folder(self) -> Path:
        """Where its scene files and expected.json are shipped."""
        return self.root / self.name

    def scene_file(self, part: BenchmarkPart) -> Path:
        return self.folder / f"{part.key}.jsonl.gz"

    @property
    def objects(self) -> list[str]:
        return list(dict.fromkeys(p.object for p in self.parts))

    def select(self, only: str | None) -> list[BenchmarkPart]:
        """Its parts, or those of one object (a name or alias of the catalogue; ConfigError
        naming --only for another)."""
        if only is None:
            return list(self.parts)
        from sim.assets import load_catalog

        try:
            name = load_catalog(None).resolve(only)
        except ValueError:
            name = only
        parts = [p for p in self.parts if p.object == name]
        if not parts:
            raise ConfigError(f"--only {only}: {self.name} holds {', '.join(self.objects)}")
        return parts

    def digest(self) -> str:
        """16 hex digits of sha256 over its scene files' bytes (in part order): the benchmark's
        identity in results; ConfigError when one is not shipped."""
        h = hashlib.sha256()
        for part in self.parts:
            path = self.scene_file(part)
            if not path.is_file():
                raise ConfigError(f"{self.name}: scene file {path} is missing (publish it with "
                                  f"sim-bench {self.name} --publish WORK)")
            h.update(part.key.encode() + b"\0" + path.read_bytes())
        return h.hexdigest()[:16]

    def label(self) -> str:
        """``NAME@DIGEST``."""
        return f"{self.name}@{self.digest()}"


def occ_v1() -> Benchmark:
    objects = ("035_power_drill", "019_pitcher_base", "011_banana", "052_extra_large_clamp")
    common = {"camera": "ycbv", "frames_per_shard": 50}
    parts = []
    for i, obj in enumerate(objects):
        seed = 1000 * (i + 1)
        for j, support in enumerate(("random", "table", "bin")):
            parts.append(BenchmarkPart(obj, f"natural-{support}", None, {
                **common, "frames": 100, "support": support, "seed": seed + j}))
        for j in range(10):
            level = j / 10
            parts.append(BenchmarkPart(obj, f"O_{level:.2f}", level, {
                **common, "frames": 30, "seed": seed + 10 + j, "occluder": "resting",
                "occlusion": (max(0.0, level - TOLERANCE), level + TOLERANCE),
                "frames_per_shard": 30}))
    return Benchmark("rotsim-occ-v1", tuple(parts))


BENCHMARKS = {"rotsim-occ-v1": occ_v1}


def benchmark(name: str) -> Benchmark:
    """The benchmark called ``name``; ConfigError listing the known ones for another."""
    if name not in BENCHMARKS:
        raise ConfigError(f"benchmark {name!r}: expected one of {', '.join(BENCHMARKS)}")
    return BENCHMARKS[name]()
