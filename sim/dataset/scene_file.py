"""A dataset's scene file, ``scenes.jsonl.gz``: what re-rendering its frames needs, without
physics or random draws. Its one writer and its one reader.

Layout (docs/format.md): gzip (no name, no time stamp, so equal content gives equal bytes) of
JSON lines. Line 1, the header:

    {"schema": "rotsim.scenes/1", "config": {...}, "config_hash": "...", "frames": N,
     "frames_per_shard": F, "cameras": {"ycbv1": [fx, fy, cx, cy, width, height]},
     "models": {"035_power_drill": "<model digest>", ...}}

``config`` is the dataset's data config (the manifest's), ``models`` every object the scenes
hold, occluders included, with its model digest (``sim/assets/asset.py model_digest``). Then
one line per scene, in frame order:

    {"shard": k, "kind": "bin", "support": [[sx, sy, sz, cx, cy, cz], ...],
     "support_rgb": [r, g, b], "left_bin": 0, "settle_steps": 162,
     "objects": [{"name": "...", "target": true, "pose": [12 numbers]}, ...],
     "views": [{"frame": i, "camera": "ycbv1", "T_world_cam": [12 numbers],
                "occluder": null or {"name", "pose", "placement"},
                "level": null or O asked for, "attempts": 1,
                "lights": null or [key, fill, r, g, b, rx, ry, rz],
                "noise": null or [state, inc, has_uint32, uinteger]}, ...]}

A pose is the top three rows of its (4, 4) matrix, row by row, world frame, metres; every number
is the float64 the generator used, written so that it reads back bit for bit. ``noise`` is the
depth-noise generator's state (numpy's PCG64, hexadecimal) before the view drew its noise.
"""

from __future__ import annotations

import gzip
import io
import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.core.errors import ConfigError
from sim.dataset.shards import temporary_path

SCHEMA = "rotsim.scenes/1"
FILE_NAME = "scenes.jsonl.gz"
HEADER_KEYS = ("config", "frames", "frames_per_shard", "cameras", "models")
PLACEMENTS = ("resting", "floating")


def pose_to_list(T: np.ndarray) -> list[float]:
    """(4, 4) rigid pose -> its 12 top-row numbers as Python floats (exact)."""
    return [float(x) for x in np.asarray(T, np.float64)[:3].ravel()]


def pose_from_list(values: list[float]) -> np.ndarray:
    """12 numbers (``pose_to_list``) -> (4, 4) float64 pose."""
    T = np.eye(4)
    T[:3] = np.asarray(values, np.float64).reshape(3, 4)
    return T


def noise_to_list(state: dict) -> tuple[str, ...]:
    """A PCG64 ``bit_generator.state`` -> 4 hexadecimal strings."""
    inner = state["state"]
    return tuple(hex(int(x)) for x in (inner["state"], inner["inc"], state["has_uint32"],
                                       state["uinteger"]))


def noise_from_list(values: list[str]) -> dict:
    """4 hexadecimal strings (``noise_to_list``) -> a PCG64 ``bit_generator.state``."""
    state, inc, has_uint32, uinteger = (int(x, 16) for x in values)
    return {"bit_generator": "PCG64", "state": {"state": state, "inc": inc},
            "has_uint32": has_uint32, "uinteger": uinteger}


@dataclass(frozen=True)
class PlacedRecord:
    """An occluder placed for one view: its name, (4, 4) world pose and placement."""

    name: str
    pose: np.ndarray
    placement: str


@dataclass(frozen=True)
class ViewRecord:
    """One frame: its global index, camera name, (4, 4) camera pose T_world_cam (OpenCV), the
    occluder placed for it, the O level asked for (None: not controlled), the views tried,
    realistic shading's light draw (8 numbers, ``sim/render/renderer.py Lights``) or None, and
    the depth-noise generator's state before the view (``noise_to_list``) or None."""

    frame: int
    camera: str
    T_world_cam: np.ndarray
    occluder: PlacedRecord | None = None
    level: float | None = None
    attempts: int = 1
    lights: tuple[float, ...] | None = None
    noise: tuple[str, ...] | None = None

    def to_json(self) -> dict:
        occ = None if self.occluder is None else {
            "name": self.occluder.name, "pose": pose_to_list(self.occluder.pose),
            "placement": self.occluder.placement}
        return {"frame": self.frame, "camera": self.camera,
                "T_world_cam": pose_to_list(self.T_world_cam), "occluder": occ,
                "level": self.level, "attempts": self.attempts,
                "lights": None if self.lights is None else list(self.lights),
                "noise": None if self.noise is None else list(self.noise)}

    @classmethod
    def from_json(cls, d: dict) -> ViewRecord:
        occ = d.get("occluder")
        return cls(int(d["frame"]), str(d["camera"]), pose_from_list(d["T_world_cam"]),
                   None if occ is None else PlacedRecord(occ["name"], pose_from_list(occ["pose"]),
                                                         occ["placement"]),
                   d.get("level"), int(d.get("attempts", 1)),
                   None if d.get("lights") is None else tuple(d["lights"]),
                   None if d.get("noise") is None else tuple(d["noise"]))


@dataclass(frozen=True)
class SceneRecord:
    """One settled scene and its views.

    names : the objects, targets first.  poses : (N, 4, 4) float64 world poses after settling.
    is_target : (N,) bool.  support : (B, 6) boxes, size (3) then centre (3), metres.
    """

    shard: int
    kind: str
    support: np.ndarray
    support_rgb: tuple[float, float, float]
    names: tuple[str, ...]
    poses: np.ndarray
    is_target: np.ndarray
    left_bin: int
    settle_steps: int
    views: tuple[ViewRecord, ...]

    def to_json(self) -> dict:
        return {"shard": self.shard, "kind": self.kind,
                "support": [[float(x) for x in box] for box in self.support],
                "support_rgb": [float(x) for x in self.support_rgb],
                "left_bin": self.left_bin, "settle_steps": self.settle_steps,
                "objects": [{"name": n, "target": bool(t), "pose": pose_to_list(T)}
                            for n, t, T in zip(self.names, self.is_target, self.poses)],
                "views": [v.to_json() for v in self.views]}

    @classmethod
    def from_json(cls, d: dict) -> SceneRecord:
        objects = d["objects"]
        return cls(int(d["shard"]), str(d["kind"]), np.asarray(d["support"], np.float64),
                   tuple(d["support_rgb"]), tuple(o["name"] for o in objects),
                   np.stack([pose_from_list(o["pose"]) for o in objects]),
                   np.array([o["target"] for o in objects], bool), int(d["left_bin"]),
                   int(d["settle_steps"]), tuple(ViewRecord.from_json(v) for v in d["views"]))

    @property
    def object_names(self) -> set[str]:
        """The objects of the scene and of its views' occluders."""
        return set(self.names) | {v.occluder.name for v in self.views if v.occluder}


@dataclass(frozen=True)
class SceneFile:
    """A scene file's header (a dict, the layout's line 1) and its scenes."""

    header: dict
    scenes: tuple[SceneRecord, ...]

    def shard(self, k: int) -> list[SceneRecord]:
        return [s for s in self.scenes if s.shard == k]


def check_records(scenes: SceneFile, where: str) -> None:
    """ConfigError naming ``where`` and the first record that a replay could not render: the
    views must be frames 0 .. N-1 in order, each in shard frame // F, by a camera of the header,
    its occluder an object of ``models`` placed ``resting`` or ``floating``, its lights 8
    numbers."""
    header, frame = scenes.header, 0
    for scene in scenes.scenes:
        unknown = sorted(scene.object_names - set(header["models"]))
        if unknown:
            raise ConfigError(f"{where}: object {unknown[0]} has no model digest in its header")
        for view in scene.views:
            wrong = _view_problem(view, scene.shard, frame, header)
            if wrong:
                raise ConfigError(f"{where}: view {frame} has {wrong}")
            frame += 1
    if frame != header["frames"]:
        raise ConfigError(f"{where}: {frame} views, its header says {header['frames']} frames")


def _view_problem(view: ViewRecord, shard: int, frame: int, header: dict) -> str | None:
    """What keeps ``view``, the scene file's view number ``frame``, of a scene of ``shard``,
    from being rendered; None when nothing does."""
    if view.frame != frame:
        return f"frame {view.frame}, expected {frame}"
    if shard != frame // header["frames_per_shard"]:
        return f"shard {shard}, expected {frame // header['frames_per_shard']}"
    if view.camera not in header["cameras"]:
        return f"camera {view.camera!r}, not one of {sorted(header['cameras'])}"
    if view.occluder is not None and view.occluder.placement not in PLACEMENTS:
        return f"occluder placement {view.occluder.placement!r}"
    if view.lights is not None and len(view.lights) != 8:
        return f"{len(view.lights)} light numbers, expected 8"
    return None


def encode_lines(records: Iterable[SceneRecord]) -> list[str]:
    """Each record as one line of compact JSON."""
    return [json.dumps(r.to_json(), separators=(",", ":")) for r in records]


def decode_lines(lines: Iterable[str]) -> list[SceneRecord]:
    return [SceneRecord.from_json(json.loads(line)) for line in lines]


def write_scene_file(path: Path, header: dict, lines: Iterable[str]) -> Path:
    """Write the header and the scene lines (``encode_lines``) atomically; equal content gives
    equal bytes."""
    buffer = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, mtime=0, compresslevel=9) as gz:
        gz.write((json.dumps({"schema": SCHEMA, **header}, sort_keys=True,
                             separators=(",", ":")) + "\n").encode())
        for line in lines:
            gz.write((line + "\n").encode())
    tmp = temporary_path(path)
    tmp.write_bytes(buffer.getvalue())
    os.replace(tmp, path)
    return path


def _lines(path: Path) -> Iterator[str]:
    with gzip.open(path, "rt") as fh:
        for line in fh:
            if line.strip():
                yield line


def read_scene_file(path: str | Path, flag: str = "--scenes") -> SceneFile:
    """The scene file at ``path``, or ConfigError naming ``flag``, the file and what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{flag} {path}: no such file")
    try:
        lines = _lines(path)
        header = json.loads(next(lines))
        if header.get("schema") != SCHEMA:
            raise ConfigError(f"{flag} {path}: not a {SCHEMA} file (schema "
                              f"{header.get('schema')!r})")
        missing = [k for k in HEADER_KEYS if k not in header]
        if missing:
            raise ConfigError(f"{flag} {path}: its header lacks {', '.join(missing)}")
        scenes = SceneFile(header, tuple(decode_lines(lines)))
        check_records(scenes, f"{flag} {path}")
        return scenes
    except ConfigError:
        raise
    except (OSError, EOFError, StopIteration, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{flag} {path}: not a readable scene file "
                          f"({type(exc).__name__}: {exc})") from None
