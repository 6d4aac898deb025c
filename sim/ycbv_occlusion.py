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

from sim.assets import Asset
from sim.assets.loader import load_ycbv_model
from sim.camera import Intrinsics
from sim.geometry import transform_points
from sim.occlusion import count_silhouettes, occlusion_factor, projected_boxes
from sim.render import Renderer, to_render_mesh
from sim.shards import temporary_path
from sim.ycbv import YCBVFrame, YCBVideo


class OcclusionCalculator:
    """Renders model silhouettes for YCB-Video frames; one renderer per intrinsics."""

    def __init__(self, dataset: YCBVideo):
        self.dataset = dataset
        self._models: dict[int, Asset] = {}
        self._meshes: dict[int, object] = {}
        self._renderers: dict[Intrinsics, Renderer] = {}

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def model(self, class_id: int) -> Asset:
        if class_id not in self._models:
            folder = self.dataset.models_dir() / self.dataset.model_name(class_id)
            self._models[class_id] = load_ycbv_model(folder, class_id)
        return self._models[class_id]

    def frame(self, frame: YCBVFrame) -> list[dict]:
        """Per object of the frame: class_id, visible_px, full_px, full_px_trunc, occlusion,
        occlusion_trunc."""
        h, w = frame.label.shape
        K = Intrinsics.from_matrix(frame.K, w, h)
        if K not in self._renderers:
            self._renderers[K] = Renderer(K)
        renderer = self._renderers[K]
        nodes, hulls = [], []
        for cid, pose in zip(frame.class_ids, frame.poses):
            asset = self.model(int(cid))
            if cid not in self._meshes:
                self._meshes[cid] = to_render_mesh(asset.mesh)
            nodes.append(renderer.add(self._meshes[cid], pose))
            hulls.append(transform_points(np.asarray(asset.mesh.convex_hull.vertices), pose))
        try:
            sil = count_silhouettes(renderer, np.eye(4), nodes, projected_boxes(K, hulls))
        finally:
            for node in nodes:
                renderer.remove(node)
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
    path = cache_path(dataset.root)
    cache = json.loads(path.read_text()) if path.exists() else {}
    todo = [f for f in frame_ids if f not in cache]
    if todo:
        calc = OcclusionCalculator(dataset)
        try:
            for i, fid in enumerate(tqdm(todo, desc="occlusion", unit="frame",
                                         disable=not progress)):
                cache[fid] = calc.frame(dataset.read_frame(fid))
                if (i + 1) % 200 == 0:
                    _write(path, cache)
        finally:
            calc.close()
            _write(path, cache)
    return {f: cache[f] for f in frame_ids}


def _write(path: Path, cache: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    tmp.write_text(json.dumps(cache))
    os.replace(tmp, path)
