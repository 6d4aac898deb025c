"""Objects rendered alone at given poses: their full silhouettes (in-frame masks, counts on the
3x canvas, boxes), for what a dataset's files do not hold (BOP's mask/, the in-frame O)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from sim.annotate.occlusion import SilhouetteCounts, count_silhouettes
from sim.assets import Asset
from sim.core.camera import Intrinsics
from sim.core.errors import ExportError
from sim.core.geometry import transform_points
from sim.render.renderer import Renderer, to_render_mesh


class Silhouettes:
    """One renderer per camera; models by class (or BOP object) id: those of ``assets``, and
    others from ``load(id)`` on first use (when given)."""

    def __init__(self, assets: dict[int, Asset],
                 load: Callable[[int], Asset] | None = None):
        self._assets = dict(assets)
        self._load = load
        self._renderers: dict[Intrinsics, Renderer] = {}
        self._meshes: dict[tuple, object] = {}  # (camera, id): a mesh binds to one context

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def counts(self, camera: Intrinsics, ids: Sequence[int], poses: np.ndarray,
               keep_masks: bool = True) -> SilhouetteCounts:
        """SilhouetteCounts (masks included unless ``keep_masks`` is False) of objects ``ids``
        at (N, 4, 4) camera poses."""
        if camera not in self._renderers:
            self._renderers[camera] = Renderer(camera)
        renderer = self._renderers[camera]
        assets = [self.asset(int(i)) for i in ids]
        poses = np.asarray(poses, np.float64).reshape(-1, 4, 4)
        nodes = [renderer.add(self._mesh(camera, a), T) for a, T in zip(assets, poses)]
        try:
            hulls = [transform_points(np.asarray(a.mesh.convex_hull.vertices), T)
                     for a, T in zip(assets, poses)]
            return count_silhouettes(renderer, np.eye(4), nodes, hulls, keep_masks)
        finally:
            for node in nodes:
                renderer.remove(node)

    def asset(self, object_id: int) -> Asset:
        """The model of ``object_id``; ExportError when there is none."""
        if object_id not in self._assets and self._load is not None:
            self._assets[object_id] = self._load(object_id)
        if object_id not in self._assets:
            raise ExportError(f"object {object_id}: no model for it (give the models folder "
                              "the data was made with)")
        return self._assets[object_id]

    def _mesh(self, camera: Intrinsics, asset: Asset):
        key = (camera, asset.class_id)
        if key not in self._meshes:
            self._meshes[key] = to_render_mesh(asset.mesh)
        return self._meshes[key]
