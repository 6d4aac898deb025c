"""Occlusion factor of YCB-Video objects, as the paper computes it, with a cache.

lambda = the object's pixels in the frame's label image; mu = pixels of its model rendered
alone at the ground-truth pose with the frame's own intrinsics, by the generator's renderer
(in-frame, and truncation-aware on the 3x canvas). O = 1 - lambda / mu is kept as computed:
the dataset's labels are not our renderings, so O can fall slightly below 0.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sim.annotate.occlusion import occlusion_factor
from sim.annotate.silhouettes import Silhouettes
from sim.assets import Asset
from sim.assets.loader import load_ycbv_model
from sim.core.camera import Intrinsics
from sim.dataset.shards import temporary_path
from sim.formats.ycbv_reader import YCBVFrame, YCBVideo


class OcclusionCalculator:
    """Renders model silhouettes for YCB-Video frames (``Silhouettes``: one renderer per
    intrinsics, each with its own render meshes), models loaded from the dataset on first use."""

    def __init__(self, dataset: YCBVideo):
        self.dataset = dataset
        self._silhouettes = Silhouettes({}, load=self._load_model)

    def close(self) -> None:
        self._silhouettes.close()

    def _load_model(self, class_id: int) -> Asset:
        folder = self.dataset.models_dir() / self.dataset.model_name(class_id)
        return load_ycbv_model(folder, class_id)

    def frame(self, frame: YCBVFrame) -> list[dict]:
        """Per object of the frame: class_id, visible_px, full_px, full_px_trunc, occlusion,
        occlusion_trunc."""
        h, w = frame.label.shape
        K = Intrinsics.from_matrix(frame.K, w, h)
        sil = self._silhouettes.counts(K, frame.class_ids, frame.poses, keep_masks=False)
        visible = np.array([np.count_nonzero(frame.label == c) for c in frame.class_ids])
        occ = occlusion_factor(visible, sil.full_px)
        occ_t = occlusion_factor(visible, sil.full_px_trunc)
        return [{"class_id": int(c), "visible_px": int(v), "full_px": int(f),
                 "full_px_trunc": int(t), "occlusion": float(o), "occlusion_trunc": float(ot)}
                for c, v, f, t, o, ot in zip(frame.class_ids, visible, sil.full_px,
                                             sil.full_px_trunc, occ, occ_t)]


def cache_path(root: Path) -> Path:
    base = Path(os.environ.get("ROTSIM_CACHE", Path.home() / ".cache" / "rotsim"))
    digest = hashlib.sha256(str(root.resolve()).encode()).hexdigest()[:12]
    return base / "ycbv" / digest / "occlusion.json"


def occlusion_table(dataset: YCBVideo, frame_ids: list[str], progress: bool = True) -> dict:
    """frame id -> per-object occlusion records; computed once, then read from the cache."""
    calc = OcclusionCalculator(dataset)
    try:
        return _cached(cache_path(dataset.root), frame_ids, "occlusion", progress, 200,
                       lambda fid: calc.frame(dataset.read_frame(fid)))
    finally:
        calc.close()


def segment_pixels(frame: YCBVFrame) -> dict[str, int]:
    """Class id (as a string) -> pixels labelled with it that have a depth value (the points
    of its segment), for every object the frame's meta lists."""
    valid = frame.depth > 0
    return {str(int(c)): int(np.count_nonzero((frame.label == c) & valid))
            for c in frame.class_ids}


def segment_pixel_table(dataset: YCBVideo, frame_ids: list[str],
                        progress: bool = True) -> dict[str, dict[str, int]]:
    """frame id -> ``segment_pixels``; computed once, cached beside the occlusion cache."""
    path = cache_path(dataset.root).with_name("segment_px.json")
    return _cached(path, frame_ids, "segment pixels", progress, 2000,
                   lambda fid: segment_pixels(dataset.read_frame(fid)))


def _cached(path: Path, frame_ids: list[str], desc: str, progress: bool, every: int,
            compute) -> dict:
    """frame id -> compute(frame id) for ``frame_ids``, from and into the JSON cache ``path``
    (written every ``every`` new frames and at the end)."""
    cache = json.loads(path.read_text()) if path.exists() else {}
    todo = [f for f in frame_ids if f not in cache]
    if todo:
        try:
            for i, fid in enumerate(tqdm(todo, desc=desc, unit="frame", disable=not progress)):
                cache[fid] = compute(fid)
                if (i + 1) % every == 0:
                    _write(path, cache)
        finally:
            _write(path, cache)
    return {f: cache[f] for f in frame_ids}


def _write(path: Path, cache: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    tmp.write_text(json.dumps(cache))
    os.replace(tmp, path)
