"""A benchmark's published expectations, and a rendered folder compared with them.

``expected.json`` (sim/bench/definition.py) holds, per part (``object/name``) and frame, the
frame's pose digest and its targets' O as published:

    {"benchmark": "rotsim-occ-v1", "digest": "...", "tolerance": 0.005,
     "parts": {"035_power_drill/O_0.30": [["<pose digest>", [0.3012]], ...], ...}}

The pose digest is 16 hex digits of sha256 over the frame's instance rows: instance_id and
class_id (int32) and pose (float32, object to camera), in row order. Poses come from the scene
file, so they must match exactly; O is counted in pixels, which another machine's rasteriser
may round otherwise, so it must match within ``TOLERANCE``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.dataset.instances import read_instances
from sim.dataset.shards import open_shard

#: how far a target's O may lie from the published one (rasteriser rounding)
TOLERANCE = 0.005


@dataclass(frozen=True)
class FrameExpectation:
    """One frame: its pose digest and its targets' O, in row order."""

    poses: str
    occlusion: tuple[float, ...]

    def to_json(self) -> list:
        return [self.poses, [round(o, 6) for o in self.occlusion]]

    @classmethod
    def from_json(cls, value: list) -> FrameExpectation:
        return cls(value[0], tuple(value[1]))


def frame_expectations(dataset: str | Path) -> list[FrameExpectation]:
    """The FrameExpectation of every frame of a dataset folder, in frame order."""
    out = []
    for path in sorted(Path(dataset).glob("shard-*.h5")):
        with open_shard(path) as h5:
            table = read_instances(h5, ["frame", "instance_id", "class_id", "pose",
                                        "occlusion", "is_target"])
        for f in np.unique(table["frame"]):
            rows = table["frame"] == f
            h = hashlib.sha256()
            for key, dtype in (("instance_id", np.int32), ("class_id", np.int32),
                               ("pose", np.float32)):
                h.update(np.ascontiguousarray(table[key][rows], dtype).tobytes())
            targets = rows & table["is_target"]
            out.append(FrameExpectation(h.hexdigest()[:16],
                                        tuple(float(o) for o in table["occlusion"][targets])))
    return out


@dataclass(frozen=True)
class Difference:
    """The first frame of a part that differs from the published one, and how."""

    part: str
    frame: int
    what: str

    def __str__(self) -> str:
        return f"{self.part} frame {self.frame}: {self.what}"


def first_difference(part: str, published: list[FrameExpectation],
                     rendered: list[FrameExpectation]) -> Difference | None:
    """The first frame whose poses differ or one of whose targets' O lies more than TOLERANCE
    from the published value; None when every frame agrees."""
    for f, (want, got) in enumerate(zip(published, rendered)):
        if want.poses != got.poses:
            return Difference(part, f, f"poses differ (digest {got.poses}, published "
                                       f"{want.poses})")
        if len(want.occlusion) != len(got.occlusion):
            return Difference(part, f, f"{len(got.occlusion)} targets, published "
                                       f"{len(want.occlusion)}")
        far = [(g, w) for g, w in zip(got.occlusion, want.occlusion) if abs(g - w) > TOLERANCE]
        if far:
            return Difference(part, f, f"target O {far[0][0]:.4f}, published {far[0][1]:.4f} "
                                       f"(more than {TOLERANCE} apart)")
    if len(published) != len(rendered):
        return Difference(part, min(len(published), len(rendered)),
                          f"{len(rendered)} frames rendered, {len(published)} published")
    return None


def write_expected(path: Path, benchmark: str, digest: str,
                   parts: dict[str, list[FrameExpectation]]) -> Path:
    data = {"benchmark": benchmark, "digest": digest, "tolerance": TOLERANCE,
            "parts": {k: [e.to_json() for e in v] for k, v in parts.items()}}
    path.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    return path


def read_expected(path: Path) -> tuple[str, dict[str, list[FrameExpectation]]]:
    """(digest, part -> its frames' expectations) of an expected.json."""
    data = json.loads(path.read_text())
    return data["digest"], {k: [FrameExpectation.from_json(e) for e in v]
                            for k, v in data["parts"].items()}
