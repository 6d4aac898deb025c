"""What every writer reads from a sim-generate dataset: frames in order, their camera, the
models to export."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from sim.assets import Asset, Catalog, load_catalog
from sim.core.camera import YCBV_CAMERA_1, YCBV_CAMERA_2
from sim.core.errors import ExportError
from sim.core.ycbv_classes import YCBV_CLASSES
from sim.dataset.instances import read_instances
from sim.dataset.shards import frame_intrinsics, open_shard

#: YCB-Video's two cameras (docs/design.md): fx, fy, cx, cy at 640 x 480.
YCBV_CAMERAS = {1: YCBV_CAMERA_1, 2: YCBV_CAMERA_2}
CAMERA_TOLERANCE_PX = 1e-3


def ycbv_camera(K: np.ndarray, width: int, height: int) -> int | None:
    """1 or 2 when (K, size) is YCB-Video's camera 1 or 2 (within 1e-3 px), else None."""
    if (int(width), int(height)) != (640, 480):
        return None
    K = np.asarray(K, float)
    mine = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])
    for cam, params in YCBV_CAMERAS.items():
        if np.all(np.abs(mine - np.array(params)) <= CAMERA_TOLERANCE_PX):
            return cam
    return None


@dataclass
class ShardInfo:
    """One shard's path, frame count and cameras: Ks (F, 3, 3) pixels, one per frame, the
    image width and height, depth_scale (metres per depth unit)."""

    path: Path
    frames: int
    Ks: np.ndarray
    width: int
    height: int
    depth_scale: float

    def camera_key(self, f: int) -> tuple:
        """Hashable identity of frame f's camera (frames of one key may share a sequence)."""
        return (*np.round(self.Ks[f], 6).ravel().tolist(), self.width, self.height)

    def runs(self) -> list[tuple[int, int]]:
        """[first, stop) frame ranges of one camera each, in order."""
        out, first = [], 0
        for f in range(1, self.frames + 1):
            if f == self.frames or self.camera_key(f) != self.camera_key(first):
                out.append((first, f))
                first = f
        return out


@dataclass
class DatasetFrame:
    """One frame of a shard: the open file, the frame index, and its instance rows.

    rows : (n,) indices into the shard's instance table.  table : the whole table as arrays.
    """

    h5: h5py.File
    index: int
    rows: np.ndarray
    table: dict[str, np.ndarray]
    shard: ShardInfo

    @property
    def K(self) -> np.ndarray:
        """(3, 3) intrinsics of this frame's camera, pixels."""
        return self.shard.Ks[self.index]


class Dataset:
    """A sim-generate dataset as the writers see it."""

    def __init__(self, root: Path):
        self.root = Path(root)
        manifest = self.root / "manifest.json"
        if not manifest.exists():
            raise ExportError(f"{self.root}: no manifest.json (not a sim-generate dataset)")
        self.manifest = json.loads(manifest.read_text())
        self.shards = [self._info(p) for p in sorted(self.root.glob("shard-*.h5"))]
        if not self.shards:
            raise ExportError(f"{self.root}: no shard-*.h5 files")

    @staticmethod
    def _info(path: Path) -> ShardInfo:
        with open_shard(path) as h5:
            missing = [m for m in ("depth", "instance") if m not in h5]
            if missing:
                raise ExportError(f"{path}: no {' or '.join(missing)} images (generate with "
                                  "--modalities including depth,instance to export)")
            return ShardInfo(path, int(h5["depth"].shape[0]), frame_intrinsics(h5),
                             int(h5.attrs["width"]), int(h5.attrs["height"]),
                             float(h5.attrs["depth_scale"]))

    @property
    def classes(self) -> dict[int, str]:
        return {int(k): v for k, v in self.manifest["classes"].items()}

    def catalog(self) -> Catalog:
        return load_catalog(self.manifest["config"].get("assets"))

    def frames(self, shards: list[ShardInfo] | None = None) -> Iterator[DatasetFrame]:
        """Every frame of the given shards (default all), in order."""
        for info in self.shards if shards is None else shards:
            with open_shard(info.path) as h5:
                table = read_instances(h5)
                for f in range(info.frames):
                    rows = np.flatnonzero(table["frame"] == f)
                    yield DatasetFrame(h5, f, rows, table, info)


def export_models(catalog: Catalog, classes: dict[int, str]) -> list[Asset]:
    """The models an export writes, by class id: every YCB-Video class the catalogue holds
    (readers open all 21), then the dataset's other classes."""
    names = {**{cid: n for cid, n in YCBV_CLASSES.items() if n in catalog.names},
             **{cid: n for cid, n in classes.items() if n in catalog.names}}
    return [catalog.get(names[cid]) for cid in sorted(names)]
