"""Write a synthetic dataset in the YCB-Video layout (``sim-export --format ycbv``).

Sequences follow YCB-Video's camera rule, which the widely used loaders rely on (DenseFusion's
``datasets/ycb/dataset.py`` and the loaders derived from it pick the intrinsics from the
sequence number and ignore ``intrinsic_matrix``): camera-1 frames go into sequences 0000-0059,
camera-2 frames into 0060 and later, each frame by its own camera (a shard of ``--camera
ycbv`` holds both). Frames are packed into sequences of
``frames_per_sequence`` (YCB-Video's hold 1,000 to 2,500); frames with intrinsics of neither
camera get sequences of their own after the camera-2 ones, with a warning naming the readers
that will misread them (``other_intrinsics_ok`` silences it).

Per frame ``data/SSSS/FFFFFF`` (frames numbered from 1): colour PNG, 16-bit depth PNG
(metres = value / factor_depth), uint8 label PNG of class ids (background and support 0), and
``-meta.mat`` (zlib-compressed MATLAB 5) with YCB-Video's fields for the objects visible in the
frame: ``poses`` 3x4xN, ``cls_indexes`` Nx1, ``intrinsic_matrix``, ``factor_depth``, ``center``,
``rotation_translation_matrix``, ``vertmap`` (object coordinates of each labelled pixel with
depth, to 2^-14 m). ``models/<name>/textured.obj`` and ``points.xyz``
(full precision) for every YCB-Video class the catalogue holds and any other class used;
``image_sets/`` with YCB-Video's list names and line format (``SSSS/FFFFFF``): ``classes.txt``
(YCB-Video's order, line i = class i + 1), ``train.txt``, ``val.txt`` (the test sequences:
the last fifth, at least one), ``trainval.txt`` and ``keyframe.txt`` (the test frames).
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import scipy.io
from tqdm import tqdm

from sim.assets import Asset
from sim.core.errors import ExportError
from sim.core.geometry import backproject
from sim.core.ycbv_classes import YCBV_CLASSES
from sim.formats.dataset_frames import Dataset, DatasetFrame, ShardInfo, export_models, ycbv_camera

CAMERA_1_SEQUENCES = 60  # 0000-0059
DEFAULT_FRAMES_PER_SEQUENCE = 1000
#: The vertmap is rounded to multiples of 2^-14 m (0.06 mm, finer than the 0.1 mm depth it is
#: computed from), so that zlib finds the float32 mantissas' low bits zero: about 3x smaller.
VERTMAP_STEP_M = 2.0 ** -14
MISREADING_READERS = ("DenseFusion (datasets/ycb/dataset.py)", "PVN3D", "FFB6D",
                      "and other loaders derived from DenseFusion's")


@dataclass(frozen=True)
class YCBVExportConfig:
    """frames_per_sequence: None = 1,000, or more where camera-1 frames would otherwise
    need more than 60 sequences. test_fraction: share of sequences in val/keyframe."""

    frames_per_sequence: int | None = None
    test_fraction: float = 0.2
    other_intrinsics_ok: bool = False

    def __post_init__(self):
        if self.frames_per_sequence is not None and self.frames_per_sequence < 1:
            raise ExportError("--frames-per-sequence: expected a positive count, got "
                              f"{self.frames_per_sequence}")
        if not 0.0 <= self.test_fraction <= 1.0:
            raise ExportError(f"--test-fraction: expected a value in [0, 1], got "
                              f"{self.test_fraction}")


@dataclass
class Sequence:
    """A sequence number and the shards whose frames fill it, in order: (shard, first, stop)."""

    number: int
    camera: int | None
    parts: list[tuple[ShardInfo, int, int]]

    @property
    def frames(self) -> int:
        return sum(stop - first for _, first, stop in self.parts)


Piece = tuple[ShardInfo, int, int]  # frames [first, stop) of one shard, of one camera


def plan_sequences(shards: list[ShardInfo], config: YCBVExportConfig) -> list[Sequence]:
    """Assign every frame a sequence by the camera rule (see the module docstring), each
    frame by its own camera."""
    groups: dict[tuple, list[Piece]] = {}
    for info in shards:
        for first, stop in info.runs():
            groups.setdefault(info.camera_key(first), []).append((info, first, stop))
    by_camera: dict[int, list[list[Piece]]] = {1: [], 2: []}
    others = []
    for members in groups.values():
        info, first, _ = members[0]
        cam = ycbv_camera(info.Ks[first], info.width, info.height)
        (by_camera[cam] if cam else others).append(members)
    by_camera[1] = [p for g in by_camera[1] for p in g]
    by_camera[2] = [p for g in by_camera[2] for p in g]
    n1 = sum(stop - first for _, first, stop in by_camera[1])
    size = config.frames_per_sequence
    if size is None:
        size = max(DEFAULT_FRAMES_PER_SEQUENCE, -(-n1 // CAMERA_1_SEQUENCES))
    elif -(-n1 // size) > CAMERA_1_SEQUENCES:
        raise ExportError(f"--frames-per-sequence {size}: {n1} camera-1 frames need "
                          f"{-(-n1 // size)} sequences, but only 0000-0059 are camera 1's; give "
                          f"at least {-(-n1 // CAMERA_1_SEQUENCES)} (or leave it out)")
    sequences = _pack(by_camera[1], size, 0, 1)
    sequences += _pack(by_camera[2], size, CAMERA_1_SEQUENCES, 2)
    for group in others:
        start = max([CAMERA_1_SEQUENCES - 1] + [s.number for s in sequences]) + 1
        sequences += _pack(group, size, start, None)
    return sequences


def _pack(pieces: list[Piece], size: int, start: int, camera: int | None) -> list[Sequence]:
    sequences: list[Sequence] = []
    for info, first, end in pieces:
        while first < end:
            if not sequences or sequences[-1].frames == size:
                sequences.append(Sequence(start + len(sequences), camera, []))
            stop = min(end, first + size - sequences[-1].frames)
            sequences[-1].parts.append((info, first, stop))
            first = stop
    return sequences


def other_intrinsics_warning(sequences: list[Sequence]) -> str | None:
    """The warning for frames of neither camera, or None."""
    odd = [s for s in sequences if s.camera is None]
    if not odd:
        return None
    frames = sum(s.frames for s in odd)
    return (f"sim-export: warning: {frames} frames (sequences {odd[0].number:04d}-"
            f"{odd[-1].number:04d}) have intrinsics of neither YCB-Video camera; readers that "
            f"pick intrinsics by sequence number ({', '.join(MISREADING_READERS)}) will "
            "misplace every point of them. Each -meta.mat holds the right intrinsic_matrix. "
            "Pass --other-intrinsics-ok to export them without this warning.")


def export_ycbv(dataset: Path, out: Path, config: YCBVExportConfig = YCBVExportConfig()) -> int:
    """Export every frame of ``dataset`` to ``out``; returns the number of frames."""
    data = Dataset(dataset)
    sequences = plan_sequences(data.shards, config)
    warning = other_intrinsics_warning(sequences)
    if warning and not config.other_intrinsics_ok:
        print(warning, file=sys.stderr)
    n_test = max(1, int(round(config.test_fraction * len(sequences)))) \
        if config.test_fraction > 0 else 0
    test_numbers = {s.number for s in sequences[len(sequences) - n_test:]}
    lists: dict[str, list[str]] = {"train": [], "val": []}
    total = sum(s.frames for s in sequences)
    with tqdm(total=total, desc="sim-export ycbv", unit="frame") as bar:
        for seq in sequences:
            folder = out / "data" / f"{seq.number:04d}"
            folder.mkdir(parents=True, exist_ok=True)
            index = 0
            for info, first, stop in seq.parts:
                for frame in data.frames([info]):
                    if not first <= frame.index < stop:
                        continue
                    index += 1
                    write_frame(folder / f"{index:06d}", frame)
                    lists["val" if seq.number in test_numbers else "train"].append(
                        f"{seq.number:04d}/{index:06d}")
                    bar.update(1)
    write_lists(out / "image_sets", lists, data.classes)
    write_models(out / "models", export_models(data.catalog(), data.classes))
    return total


def write_lists(folder: Path, lists: dict[str, list[str]], classes: dict[int, str]) -> None:
    """YCB-Video's image_sets: train, val, trainval, keyframe (= val) and classes.txt."""
    folder.mkdir(parents=True, exist_ok=True)
    named = {**lists, "trainval": lists["train"] + lists["val"], "keyframe": lists["val"]}
    for name, ids in named.items():
        (folder / f"{name}.txt").write_text("".join(f"{i}\n" for i in ids))
    names = {**classes, **YCBV_CLASSES}  # ids 1-21 by their YCB-Video names, as the folders
    (folder / "classes.txt").write_text(
        "".join(f"{names.get(i, f'class_{i}')}\n" for i in range(1, max(names) + 1)))


def write_models(folder: Path, assets: Iterable[Asset],
                 source: Callable[[str], str] | None = None) -> None:
    """A YCB-Video models folder: ``<name>/textured.obj`` (metres) and ``points.xyz`` (full
    float64 precision, one point per line, single spaces: what DenseFusion's reader splits on),
    each object folder written whole (temporary name, then renamed); and ``models_info.json``
    keyed by name (class id, mass, extents, symmetry, also as BOP's ``symmetries_*`` keys), so
    that loading the folder again keeps each object's own symmetry rather than the YCB-Video
    declarations, which hold in YCB-Video's model frames only. ``source(name)``, when given,
    is recorded too."""
    folder.mkdir(parents=True, exist_ok=True)
    info = {}
    for asset in assets:
        # a YCB-Video class's folder has the class's name, whatever model stands in for it
        # (a BOP model keeps its own name in the catalogue: sim/assets/class_table.py)
        name = YCBV_CLASSES.get(asset.class_id, asset.name)
        target, tmp = folder / name, folder / f".{name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        asset.mesh.export(tmp / "textured.obj")
        np.savetxt(tmp / "points.xyz", asset.model_points, fmt="%.17g", delimiter=" ")
        shutil.rmtree(target, ignore_errors=True)
        tmp.replace(target)
        info[name] = {"class_id": asset.class_id, "mass_kg": asset.mass,
                      "extents_m": np.round(asset.extents, 6).tolist(),
                      "symmetry": asset.symmetry.to_json(),
                      **({"source": source(asset.name)} if source else {}),
                      **asset.symmetry.to_bop()}
    (folder / "models_info.json").write_text(json.dumps(info, indent=1))


def write_frame(base: Path, frame: DatasetFrame) -> None:
    """The four files of one frame (objects with visible pixels only in the meta)."""
    h5, f, t = frame.h5, frame.index, frame.table
    K = frame.K
    factor = 1.0 / frame.shard.depth_scale
    rows = frame.rows[t["visible_px"][frame.rows] > 0]
    instance = h5["instance"][f]
    depth = h5["depth"][f]
    lut = np.zeros(256, np.uint8)
    lut[t["instance_id"][rows]] = t["class_id"][rows]
    if "rgb" in h5:
        cv2.imwrite(f"{base}-color.png", cv2.cvtColor(h5["rgb"][f], cv2.COLOR_RGB2BGR))
    cv2.imwrite(f"{base}-depth.png", depth)
    cv2.imwrite(f"{base}-label.png", lut[instance])
    poses = t["pose"][rows].astype(np.float64)
    centre = poses[:, :3, 3] @ K.T
    vertmap = np.zeros((*depth.shape, 3), np.float32)
    depth_m = depth / factor
    for r, T in zip(rows, poses):
        mask = (instance == t["instance_id"][r]) & (depth > 0)
        obj = (backproject(depth_m, K, mask) - T[:3, 3]) @ T[:3, :3]  # camera -> object
        vertmap[mask] = np.round(obj / VERTMAP_STEP_M) * VERTMAP_STEP_M
    scipy.io.savemat(f"{base}-meta.mat", {
        "poses": np.transpose(poses[:, :3, :], (1, 2, 0)),
        "cls_indexes": t["class_id"][rows].astype(np.float64).reshape(-1, 1),
        "intrinsic_matrix": K,
        "factor_depth": np.array([[factor]]),
        "center": centre[:, :2] / centre[:, 2:],
        "rotation_translation_matrix": np.eye(4)[:3],
        "vertmap": vertmap,
    }, do_compression=True)
