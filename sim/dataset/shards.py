"""The shard contract (version 2): HDF5 shards, per-shard sidecars, the manifest (docs/design.md).

Version 2 records each frame's camera (``K`` (F, 3, 3) and ``camera`` (F,) names); version 1
shards, with one ``K`` in the attributes, are read as before (``frame_intrinsics``).

A dataset is a folder: ``manifest.json`` plus ``shard-NNNNN.h5``; shard k holds frames
[k F, min((k + 1) F, N)). A shard is written under a unique temporary name and renamed when
complete, with its sidecar ``shard-NNNNN.json`` (seed, frame count, sha256). ``docs/format.md``
shows how to read one with plain h5py and numpy.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import h5py
import numpy as np
from isal import isal_zlib

from sim.core.camera import NAMED_CAMERAS

SCHEMA = "rotsim.shard/2"
#: the versions ``open_shard`` reads: 1 had one camera per shard, in its attributes
READABLE_SCHEMAS = ("rotsim.shard/1", SCHEMA)
CAMERA_NAME = "S16"  # a frame's camera name: ycbv1, ycbv2 or file
DISK_MARGIN = 1 << 20  # bytes kept free beyond a shard's estimated size

#: Codecs of the image datasets (``--compression``), each with the shuffle filter. ``gzip``
#: (level 1, the default) opens in any HDF5 reader; ``lzf`` is built into h5py (plain h5py and
#: PyTables open it, other HDF5 tools need its filter); ``zstd`` (level 1) needs the hdf5plugin
#: package to write and to read (``pip install rotsim[zstd]``). The codec does not change the
#: decoded data. scripts/bench_compression.py measures them.
ImageCodec = Literal["gzip", "lzf", "zstd"]
IMAGE_CODECS: tuple[str, ...] = get_args(ImageCodec)


def image_compression(codec: ImageCodec) -> dict:
    """h5py ``create_dataset`` keyword arguments of an image codec."""
    if codec == "gzip":
        return {"compression": "gzip", "compression_opts": 1, "shuffle": True}
    if codec == "lzf":
        return {"compression": "lzf", "shuffle": True}
    if codec == "zstd":
        return {**_hdf5plugin().Zstd(clevel=1), "shuffle": True}
    raise ValueError(f"image codec: expected one of {', '.join(IMAGE_CODECS)}, got {codec!r}")


def _hdf5plugin():
    try:
        import hdf5plugin
    except ImportError as exc:
        raise ImportError("--compression zstd: needs the hdf5plugin package "
                          "(pip install 'rotsim[zstd]')") from exc
    return hdf5plugin

#: HDF5's filter ids: shuffle and deflate (gzip)
_H5Z_SHUFFLE, _H5Z_DEFLATE = 2, 1
#: ISA-L's deflate levels are 0-3; level 1 is its fast level (``chunk_encoder``)
ISAL_LEVEL = 1


def chunk_encoder(dataset: h5py.Dataset):
    """For an image dataset of one frame per chunk whose filters are shuffle (or none) and
    deflate, a function frame -> the chunk's bytes as HDF5's filters store them (HDF5's byte
    shuffle, then a zlib stream), or None for a frame of another shape or dtype; None for any
    other layout or codec (written by h5py).

    The zlib stream is ISA-L's deflate (the ``isal`` package) at its level 1: a standard
    stream that HDF5's deflate filter, and so any HDF5 reader, decodes to the same frame. Per
    frame it encodes in 1.4 ms where zlib's level 1 (the dataset's nominal level) through
    HDF5's filters takes 6.1, for 3 % more bytes, and decodes in 4.1 ms against 2.9
    (scripts/bench_compression.py, docs/reproduce.md)."""
    if dataset.chunks != (1, *dataset.shape[1:]) or dataset.dtype.byteorder == ">":
        return None
    plist = dataset.id.get_create_plist()
    filters = [plist.get_filter(k)[:3] for k in range(plist.get_nfilters())]
    codes = [f[0] for f in filters]
    if codes not in ([_H5Z_SHUFFLE, _H5Z_DEFLATE], [_H5Z_DEFLATE]) or \
            len(filters[-1][2]) != 1:
        return None
    shuffle, dtype = codes[0] == _H5Z_SHUFFLE, dataset.dtype
    shape = dataset.shape[1:]

    def encode(image: np.ndarray) -> bytes | None:
        image = np.asarray(image)
        if image.shape != shape or image.dtype != dtype:  # h5py converts, broadcasts
            return None
        data = np.ascontiguousarray(image)
        if shuffle and dtype.itemsize > 1:  # HDF5's shuffle: byte k of every element, k = 0..
            data = np.ascontiguousarray(data.view(np.uint8).reshape(-1, dtype.itemsize).T)
        return isal_zlib.compress(data, ISAL_LEVEL)

    return encode


def write_image(dataset: h5py.Dataset, i: int, image: np.ndarray, encoder=None) -> None:
    """Frame i of an image dataset: its chunk encoded here (``encoder``, from
    ``chunk_encoder``) and written as it is, decoding to what h5py's write through HDF5's
    filters stores, at a quarter of their cost; through h5py where there is no encoder."""
    chunk = encoder(image) if encoder is not None else None
    if chunk is None:
        dataset[i] = image
    else:
        dataset.id.write_direct_chunk((i,) + (0,) * (dataset.ndim - 1), chunk)


#: Points are kept to 0.1 mm (HDF5's scale-offset filter), the resolution of the depth they
#: come from: 2,048 points cost about 10 KB instead of 19 KB. Chunks of 4,096 points, so that
#: reading one segment decompresses at most two chunks.
POINTS_COMPRESSION = {"scaleoffset": 4, "compression": "gzip", "compression_opts": 1,
                      "shuffle": True}


class ShardError(RuntimeError):
    """A damaged or unreadable shard: the message names the file and the reason."""


def shard_name(k: int) -> str:
    return f"shard-{k:05d}.h5"


def sidecar_path(shard: Path) -> Path:
    return shard.with_suffix(".json")


def temporary_path(final: Path) -> Path:
    """A name no other writer can choose: it is only ever renamed by its own writer."""
    return final.with_name(f".{final.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def sha256_file(path: Path, block: int = 1 << 22) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(block):
            digest.update(chunk)
    return digest.hexdigest()


class ShardWriter:
    """Writes one shard frame by frame under a temporary name; ``commit`` makes it visible."""

    def __init__(self, final: Path, frames: int, attrs: dict, shape: tuple[int, int],
                 modalities: tuple[str, ...], codec: ImageCodec = "gzip"):
        self.final = final
        self.tmp = temporary_path(final)
        self.frames = frames
        self._h5 = h5py.File(self.tmp, "w")
        for key, value in attrs.items():
            self._h5.attrs[key] = value
        h, w = shape
        specs = {"rgb": ((h, w, 3), np.uint8), "depth": ((h, w), np.uint16),
                 "instance": ((h, w), np.uint8)}
        compression = image_compression(codec)
        self._encoders = {}
        for name, (shp, dtype) in specs.items():
            if name in modalities:
                dataset = self._h5.create_dataset(name, (frames, *shp), dtype,
                                                  chunks=(1, *shp), **compression)
                self._encoders[name] = chunk_encoder(dataset)
        self._h5.create_dataset("K", (frames, 3, 3), np.float64)
        self._h5.create_dataset("camera", (frames,), CAMERA_NAME)
        self._rows: dict[str, list] = {}
        self._points: list[np.ndarray] = []
        self._amodal: list[np.ndarray] = []

    def write_frame(self, i: int, camera: str, K: np.ndarray, images: dict[str, np.ndarray],
                    instances: dict[str, np.ndarray], points: list[np.ndarray] | None = None,
                    amodal: list[np.ndarray] | None = None) -> None:
        """Frame i's camera (its name and (3, 3) K), images, instance rows, and (optionally)
        one point array per row and one amodal mask (COCO run lengths,
        sim/annotate/amodal.py) per row.

        Raises OSError(ENOSPC) as soon as the free disk space cannot hold the rest of the
        shard (HDF5 itself fails on a full disk only when it flushes, and not cleanly).
        """
        self._check_space(i)
        self._h5["K"][i] = K
        self._h5["camera"][i] = camera.encode()
        for name, image in images.items():
            if name in self._h5:
                write_image(self._h5[name], i, image, self._encoders.get(name))
        n = len(instances["instance_id"])
        rows = {"frame": np.full(n, i, np.int32), **instances}
        for key, value in rows.items():
            self._rows.setdefault(key, []).append(np.asarray(value))
        if points is not None:
            self._points += points
        if amodal is not None:
            self._amodal += amodal

    def write_scenes(self, lines: list[str], models: dict[str, str]) -> None:
        """The shard's scene records, one JSON line each (sim/dataset/scene_file.py): dataset
        ``scenes``, variable-length strings, with the model digest of every object in them
        (its attribute ``models``, JSON)."""
        scenes = self._h5.create_dataset("scenes", data=np.array(lines, dtype=object),
                                         dtype=h5py.string_dtype(), **_small_compression())
        scenes.attrs["models"] = json.dumps(models)

    def _check_space(self, i: int) -> None:
        if i == 0:
            return
        per_frame = self.tmp.stat().st_size / i
        needed = per_frame * (self.frames - i) * 1.2 + DISK_MARGIN
        free = shutil.disk_usage(self.tmp.parent).free
        if free < needed:
            raise OSError(errno.ENOSPC, f"No space left on device: {free / 1e6:.1f} MB free, "
                          f"about {needed / 1e6:.1f} MB needed to finish", str(self.final))

    def commit(self, sidecar: dict) -> dict:
        """Write the instance table, close, fsync, rename into place, write the sidecar."""
        table = self._h5.create_group("instances")
        for key, parts in self._rows.items():
            table.create_dataset(key, data=np.concatenate(parts), **_small_compression())
        if self._points:
            counts = np.array([len(p) for p in self._points], np.int64)
            offsets = np.concatenate([[0], np.cumsum(counts)])
            table.create_dataset("points_offsets", data=offsets)
            pts = np.concatenate(self._points).astype(np.float32).reshape(-1, 3)
            table.create_dataset("points", data=pts, chunks=(max(1, min(len(pts), 4096)), 3),
                                 **POINTS_COMPRESSION)
        if self._amodal:
            counts = np.array([len(r) for r in self._amodal], np.int64)
            table.create_dataset("amodal_offsets", data=np.concatenate([[0], np.cumsum(counts)]))
            table.create_dataset("amodal_rle", data=np.concatenate(self._amodal).astype(np.uint32),
                                 **_small_compression())
        self._h5.close()
        with open(self.tmp, "rb") as fh:
            os.fsync(fh.fileno())
        sidecar = {**sidecar, "frames": self.frames, "sha256": sha256_file(self.tmp),
                   "bytes": self.tmp.stat().st_size}
        side_tmp = temporary_path(sidecar_path(self.final))
        side_tmp.write_text(json.dumps(sidecar, indent=1))
        os.replace(self.tmp, self.final)
        os.replace(side_tmp, sidecar_path(self.final))
        return sidecar

    def abort(self) -> None:
        try:
            self._h5.close()
        except Exception:
            pass
        self.tmp.unlink(missing_ok=True)


def shard_scenes(path: Path) -> tuple[list[str], dict[str, str]] | None:
    """The scene records a shard holds and its objects' model digests
    (``ShardWriter.write_scenes``), None for a shard written before they were kept."""
    with open_shard(path) as h5:
        if "scenes" not in h5:
            return None
        lines = [x.decode() if isinstance(x, bytes) else x for x in h5["scenes"][:]]
        return lines, json.loads(h5["scenes"].attrs["models"])


def _small_compression() -> dict:
    return {"compression": "gzip", "compression_opts": 4}


@dataclass
class ShardCheck:
    ok: bool
    reason: str = ""


def check_shard(path: Path, expected_frames: int | None = None) -> ShardCheck:
    """Whether a shard is whole: its sidecar exists, the sha256 and frame count match."""
    side = sidecar_path(path)
    if not path.exists():
        return ShardCheck(False, "missing")
    if not side.exists():
        return ShardCheck(False, "no sidecar (incomplete write)")
    try:
        info = json.loads(side.read_text())
    except (OSError, json.JSONDecodeError):
        return ShardCheck(False, "sidecar unreadable")
    if path.stat().st_size != info.get("bytes"):
        return ShardCheck(False, f"size {path.stat().st_size} != {info.get('bytes')} (truncated)")
    if sha256_file(path) != info.get("sha256"):
        return ShardCheck(False, "sha256 mismatch (damaged)")
    if expected_frames is not None and info.get("frames") != expected_frames:
        return ShardCheck(False, f"holds {info.get('frames')} frames, expected {expected_frames}")
    return ShardCheck(True)


def open_shard(path: str | Path) -> h5py.File:
    """Open a shard for reading, or ShardError naming the file and why it cannot be read."""
    path = Path(path)
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise ShardError(f"{path}: cannot open shard ({exc})") from exc
    if h5.attrs.get("schema") not in READABLE_SCHEMAS:
        h5.close()
        raise ShardError(f"{path}: not a {' or '.join(READABLE_SCHEMAS)} shard (schema "
                         f"{h5.attrs.get('schema')!r})")
    return h5


def frame_intrinsics(h5: h5py.File) -> np.ndarray:
    """(F, 3, 3) K of every frame of an open shard, in pixels: version 2's per-frame ``K``,
    or version 1's one ``K`` attribute for all its frames."""
    if "K" in h5:
        return h5["K"][:]
    frames = next((h5[m].shape[0] for m in ("depth", "instance", "rgb") if m in h5), None)
    if frames is None:
        frames = int(h5["instances/frame"][:].max()) + 1 if len(h5["instances/frame"]) else 0
    return np.repeat(np.asarray(h5.attrs["K"], float)[None], frames, axis=0)


def frame_K(h5: h5py.File, f: int) -> np.ndarray:
    """(3, 3) K of frame f of an open shard (either version)."""
    return h5["K"][f] if "K" in h5 else np.asarray(h5.attrs["K"], float)


def frame_cameras(h5: h5py.File) -> list[str]:
    """(F,) camera name of every frame (version 1: ``ycbv1``, its only camera)."""
    if "camera" in h5:
        return [c.decode() for c in h5["camera"][:]]
    K = np.asarray(h5.attrs["K"], float)
    name = next((n for n, c in NAMED_CAMERAS.items() if np.allclose(c.K, K)), "file")
    return [name] * len(frame_intrinsics(h5))
