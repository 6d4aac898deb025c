"""Point segments for training: one Dataset interface over our shards and over YCB-Video.

Each item is (points (n, 3) float32, rotation label (3,) float32 axis-angle of the
object-to-camera rotation, metadata dict). The n points are drawn at random from the target's
segment every time it is read, from a generator seeded by (seed, epoch, index), so an epoch is
repeatable; the translation is removed (ground truth by default, or the segment centroid).
HDF5 files are opened lazily in each DataLoader worker (handles do not survive pickling).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import h5py
import numpy as np
import torch
from scipy.spatial.transform import Rotation

from learn.checkpoint import ObjectIdentity
from learn.segments import (
    NO_AUGMENT,
    Augment,
    Translation,
    finish,
    image_segment,
    visible_points,
)
from sim.assets import Asset, load_catalog
from sim.core.flags import check_choice
from sim.core.ycbv_classes import YCBV_CLASSES, YCBV_IDS, canonical_name
from sim.dataset.instances import read_instances
from sim.dataset.shards import frame_K, open_shard
from sim.formats.ycbv_reader import YCBVideo


class DataError(ValueError):
    """Bad data options or inputs: names the flag or path and what was expected."""


@dataclass(frozen=True, kw_only=True)
class SegmentOptions:
    """points: n sampled per read; translation: removed from the points (``Translation``);
    min_points and occlusion (lo, hi): which segments to use; seed: of the point sampling."""

    points: int = 256
    translation: Translation = "gt"
    min_points: int = 32
    occlusion: tuple[float, float] = (0.0, 1.0)
    seed: int = 0

    def __post_init__(self):
        check_choice("--translation", self.translation, Translation, DataError)


def read_manifest(root: str | Path) -> dict:
    """A sim-generate dataset's manifest.json; DataError naming ``--data`` when absent."""
    path = Path(root) / "manifest.json"
    if not path.exists():
        raise DataError(f"--data {root}: no manifest.json (not a sim-generate dataset)")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(f"--data {path}: not valid JSON ({exc.msg})") from None
    missing = [k for k in ("config", "shards") if k not in manifest]
    if missing:
        raise DataError(f"--data {path}: malformed manifest, no {' or '.join(missing)}")
    return manifest


def dataset_object(manifest: dict, object_name: str) -> tuple[Asset, str]:
    """The asset of ``object_name`` in the catalogue of a sim-generate dataset (``manifest``:
    its manifest.json, whose config names the ``--assets``) and where the catalogue has it
    from (``ObjectIdentity.asset_source``)."""
    catalog = load_catalog(manifest["config"].get("assets"))
    asset = catalog.get(object_name)
    return asset, catalog.source(asset.name)


def ycbv_class_id(object_name: str) -> int:
    """The YCB-Video class id of a name or alias; DataError when it is not a YCB-Video
    object."""
    name = canonical_name(object_name)
    if name not in YCBV_IDS:
        raise DataError(f"--object {object_name}: not a YCB-Video object")
    return YCBV_IDS[name]


def ycbv_model(data: YCBVideo, class_id: int) -> tuple[Asset, str]:
    """The model of YCB-Video class ``class_id`` in the root's ``models/`` and its source
    (``ObjectIdentity.asset_source``)."""
    from sim.assets.loader import load_ycbv_model

    return (load_ycbv_model(data.models_dir() / YCBV_CLASSES[class_id], class_id),
            f"ycbv:{data.root}")


class SegmentDataset(torch.utils.data.Dataset):
    """Common part: ``items`` (one per segment), keys, seeded point sampling.

    A key is an index (epoch 0) or an ``(epoch, index)`` pair (what GlobalBatchSampler yields):
    the points of item ``index`` in epoch ``e`` are drawn from a generator seeded by
    (seed, e, index), so that every epoch, and a resumed run, is repeatable.
    """

    items: list

    def __init__(self, options: SegmentOptions, augment: Augment):
        self.options = options
        self.augment = augment

    def __len__(self) -> int:
        return len(self.items)

    def limit(self, n: int | None) -> None:
        """Keep the first n items (e.g. to overfit a few samples)."""
        if n is not None:
            self.items = self.items[:n]

    def __getitem__(self, key: int | tuple[int, int]):
        epoch, index = key if isinstance(key, tuple) else (0, key)
        return self.read(index, np.random.default_rng([self.options.seed, epoch, index]))

    def read(self, index: int, rng: np.random.Generator):
        raise NotImplementedError

    def finish(self, points: np.ndarray, pose: np.ndarray, rng: np.random.Generator,
               rotvec: np.ndarray | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The item's input and label from its segment's points (learn/segments.py
        ``finish``, with this dataset's point count, translation and augmentations)."""
        return finish(points, pose, self.options.points, self.options.translation,
                      self.augment, rng, rotvec)

    def identity(self) -> ObjectIdentity:
        """The object frame the labels are in (for checkpoints and eval)."""
        return ObjectIdentity.of_asset(self.asset, self.asset_source)


class ShardItem(NamedTuple):
    """One target segment of a shard: its points are ``instances/points[start:stop]``;
    pose (4, 4) float64 object to camera; rotvec (3,) its rotation's axis-angle (the label)."""

    shard: int
    start: int
    stop: int
    pose: np.ndarray
    occlusion: float
    frame: int
    instance_id: int
    rotvec: np.ndarray | None = None


class ShardSegments(SegmentDataset):
    """Target segments of one object in a sim-generate dataset (``--data DIR``).

    ``shards``: the shard indices to use (the split is by shard, never by frame).
    """

    def __init__(self, root: str | Path, object_name: str,
                 options: SegmentOptions = SegmentOptions(), augment: Augment = NO_AUGMENT,
                 shards: list[int] | None = None):
        super().__init__(options, augment)
        self.root = Path(root)
        manifest = read_manifest(self.root)
        self.asset, self.asset_source = dataset_object(manifest, object_name)
        self.paths = [self.root / s["name"] for s in manifest["shards"]]
        self.shards = list(range(len(self.paths))) if shards is None else list(shards)
        rows = []
        lo, hi = options.occlusion
        for k in self.shards:
            with open_shard(self.paths[k]) as h5:
                t = read_instances(h5, ("points_offsets", "occlusion", "class_id", "is_target",
                                        "pose", "frame", "instance_id"))
                off = t["points_offsets"]
                count = np.diff(off)
                occ = t["occlusion"]
                keep = np.flatnonzero((t["class_id"] == self.asset.class_id)
                                      & t["is_target"] & (count >= options.min_points)
                                      & (occ >= lo) & (occ <= hi))
                poses, frames, iids = t["pose"], t["frame"], t["instance_id"]
                rows += [ShardItem(k, int(off[r]), int(off[r + 1]), poses[r].astype(np.float64),
                                   float(occ[r]), int(frames[r]), int(iids[r])) for r in keep]
        if not rows:
            raise DataError(f"--data {self.root}: no segments of {self.asset.name} with at least "
                            f"{options.min_points} points and occlusion in [{lo}, {hi}]")
        # the axis-angle labels at once: scipy's per-matrix call costs about 1 ms a read
        rotvecs = Rotation.from_matrix(np.stack([r.pose[:3, :3] for r in rows])).as_rotvec()
        self.items: list[ShardItem] = [r._replace(rotvec=v) for r, v in zip(rows, rotvecs)]
        self._files: dict[int, h5py.File] = {}
        self._points: dict[int, h5py.Dataset] = {}

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_files"], state["_points"] = {}, {}
        return state

    def _file(self, k: int) -> h5py.File:
        if k not in self._files:
            self._files[k] = open_shard(self.paths[k])
        return self._files[k]

    def stored_points(self, index: int) -> np.ndarray:
        """(P, 3) float32 camera-frame points stored for item ``index`` (all of them).

        Each shard's points dataset is opened once and kept: HDF5's chunk cache belongs to the
        open dataset, so segments read again (every epoch) are not decompressed again while
        their chunks stay in it."""
        item = self.items[index]
        if item.shard not in self._points:
            self._points[item.shard] = self._file(item.shard)["instances/points"]
        return self._points[item.shard][item.start:item.stop]

    def source(self, index: int) -> str:
        """``shard-NNNNN.h5:frame`` of item ``index``."""
        item = self.items[index]
        return f"{self.paths[item.shard].name}:{item.frame}"

    def read(self, index: int, rng: np.random.Generator):
        item = self.items[index]
        if self.augment.needs_images:
            h5 = self._file(item.shard)
            mask = h5["instance"][item.frame] == item.instance_id
            depth = h5["depth"][item.frame] * float(h5.attrs["depth_scale"])
            pts = image_segment(mask, depth, frame_K(h5, item.frame), self.augment, rng,
                                self.options.points)
        else:
            pts = self.stored_points(index)
        points, label = self.finish(pts, item.pose, rng, item.rotvec)
        meta = {"source": self.source(index), "occlusion": item.occlusion, "index": index}
        return points, label, meta


class ConcatSegments(SegmentDataset):
    """Several datasets of one object in one frame as one (``learn-train --more-data``): item
    i of part p comes after all items of the parts before it; each part samples its points as
    it would alone (its own options and augmentations)."""

    def __init__(self, parts: list[SegmentDataset]):
        super().__init__(parts[0].options, parts[0].augment)
        first = parts[0].identity()
        for part in parts[1:]:
            mismatch = first.frame_mismatch(part.identity())
            if mismatch is not None:
                raise DataError(f"--more-data: {part.identity().asset_source} is not in the "
                                f"object frame of {first.asset_source}: {mismatch}")
        self.parts = parts
        self.asset, self.asset_source = parts[0].asset, parts[0].asset_source
        self.items = [(p, i) for p, part in enumerate(parts) for i in range(len(part))]

    def read(self, index: int, rng: np.random.Generator):
        p, i = self.items[index]
        return self.parts[p].read(i, rng)


class YCBVSegments(SegmentDataset):
    """Ground-truth segments of one object in YCB-Video frames (``--ycbv ROOT``).

    ``frame_ids``: frames to use (e.g. a split's list, optionally plus ``data_syn``). Frames
    without the object are skipped and counted in ``skipped``. The options' filters apply when
    the dataset is built, from cached per-frame counts (``sim.formats.ycbv_occlusion``): a segment
    (label pixels with depth) of fewer than ``max(1, min_points)`` points is dropped, so no
    item is ever empty, and with an occlusion range other than [0, 1] so is a segment whose O,
    clipped to [0, 1], lies outside it. ``dropped`` counts both, by reason.
    """

    def __init__(self, root: str | Path, object_name: str, frame_ids: list[str],
                 options: SegmentOptions = SegmentOptions(), augment: Augment = NO_AUGMENT):
        super().__init__(options, augment)
        self.data = YCBVideo(root)
        self.class_id = ycbv_class_id(object_name)
        name = YCBV_CLASSES[self.class_id]
        self.data.check_frames(frame_ids)
        shown, self.skipped = self.data.frames_with(frame_ids, self.class_id)
        if not shown:
            raise DataError(f"--ycbv {root}: no frame of the list shows {name}")
        self.items, self.dropped = self._filter(shown)
        if not self.items:
            lo, hi = options.occlusion
            raise DataError(f"--ycbv {root}: no segment of {name} with at least "
                            f"{max(1, options.min_points)} points and occlusion in [{lo}, {hi}] "
                            f"({', '.join(f'{n} {r}' for r, n in self.dropped.items())})")
        self.asset, self.asset_source = ycbv_model(self.data, self.class_id)

    def _filter(self, frame_ids: list[str]) -> tuple[list[str], dict[str, int]]:
        """The frames whose segment passes the options' filters, and the dropped counts."""
        from sim.formats.ycbv_occlusion import occlusion_table, segment_pixel_table

        cid, (lo, hi) = self.class_id, self.options.occlusion
        min_points = max(1, self.options.min_points)
        progress = sys.stderr.isatty()  # a bar for a long first pass, never in a captured log
        pixels = segment_pixel_table(self.data, frame_ids, progress=progress)
        small = {f for f in frame_ids if pixels[f][str(cid)] < min_points}
        outside: set[str] = set()
        if (lo, hi) != (0.0, 1.0):
            occ = occlusion_table(self.data, [f for f in frame_ids if f not in small],
                                  progress=progress)
            outside = {f for f, rows in occ.items()
                       if not lo <= np.clip(_occlusion_of(rows, cid), 0.0, 1.0) <= hi}
        dropped = {f"fewer than {min_points} points": len(small),
                   f"occlusion outside [{lo}, {hi}]": len(outside)}
        return [f for f in frame_ids if f not in small | outside], dropped

    def read(self, index: int, rng: np.random.Generator):
        frame = self.data.read_frame(self.items[index])
        pose = frame.pose_of(self.class_id)
        if self.augment.needs_images:
            pts = image_segment(frame.label == self.class_id, frame.depth, frame.K,
                                self.augment, rng, self.options.points)
        if not self.augment.needs_images or len(pts) == 0:  # eroded away: the segment itself
            pts = visible_points(frame.label == self.class_id, frame.depth, frame.K)
        points, label = self.finish(pts, pose, rng)
        return points, label, {"source": frame.frame_id, "occlusion": float("nan"),
                               "index": index}


def _occlusion_of(rows: list[dict], class_id: int) -> float:
    return next(r["occlusion"] for r in rows if r["class_id"] == class_id)


def split_by_group(groups: list, val_fraction: float, seed: int) -> tuple[list, list]:
    """Train and validation groups (shards or sequences), never splitting a group."""
    groups = sorted(set(groups))
    if len(groups) < 2 or val_fraction <= 0:
        return groups, []
    rng = np.random.default_rng(seed)
    order = list(rng.permutation(len(groups)))
    n_val = max(1, int(round(val_fraction * len(groups))))
    val = sorted(groups[i] for i in order[:n_val])
    return [g for g in groups if g not in val], val
