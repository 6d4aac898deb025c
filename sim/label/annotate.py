"""Annotate real frames: every boxed object's pose fitted, its masks and BOP ground-truth info
computed against the real depth (``sim-annotate``'s work, without the files)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.annotate.silhouettes import Silhouettes
from sim.assets import Asset, Catalog
from sim.label.fit import ModelDepth, PoseFit, fit_pose
from sim.label.frames import Box, CameraFile, LabelError, RealFrame, read_frame
from sim.label.segment import Plane, object_segment, support_plane
from sim.label.visibility import GTInfo, gt_info, visible_mask

GOOD_FIT = 0.005  # metres: a fit whose median depth residual is larger gets a warning


@dataclass(frozen=True)
class InstanceLabel:
    """One annotated object in one frame.

    residual: median absolute z-depth difference (metres) between the real depth and the model
    rendered at ``fit.pose``, over the visible pixels with real depth. full_mask, visible_mask:
    (H, W) bool, the rendered silhouette and BOP's visible surface.
    """

    frame_id: str
    box: Box
    asset: Asset
    fit: PoseFit
    residual: float
    info: GTInfo
    full_mask: np.ndarray
    visible_mask: np.ndarray

    @property
    def good(self) -> bool:
        return self.residual <= GOOD_FIT

    def summary(self) -> dict:
        """What annotation.json records of the instance."""
        return {"frame": self.frame_id, "object": self.asset.name, "obj_id": self.asset.class_id,
                "box": list(self.box), "residual_mm": round(self.residual * 1000, 3),
                "fit_cost_mm": round(self.fit.cost * 1000, 3),
                "ambiguity_ratio": round(self.fit.ambiguity_ratio, 3),
                "runner_up_angle_deg": round(self.fit.runner_up_angle, 1),
                "unambiguous": self.fit.unambiguous,
                "visib_fract": round(self.info.visib_fract, 4)}


@dataclass(frozen=True)
class LabelledFrame:
    """A real frame, its support plane and its annotated objects (in the boxes file's order)."""

    frame: RealFrame
    plane: Plane
    instances: list[InstanceLabel]


def resolve_boxes(boxes: dict[str, dict[str, Box]], catalog: Catalog,
                  objects: tuple[str, ...] | None) -> dict[str, dict[str, Box]]:
    """The boxes with full object names, restricted to ``objects`` when given; LabelError for a
    name the catalogue does not know or an object of ``objects`` that no frame boxes."""
    wanted = None if objects is None else {_resolve(catalog, n, "--objects") for n in objects}
    resolved = {}
    for frame_id, named in boxes.items():
        resolved[frame_id] = {}
        for name, box in named.items():
            full = _resolve(catalog, name, f"--boxes frame {frame_id}")
            if wanted is None or full in wanted:
                resolved[frame_id][full] = box
    boxed = {n for named in resolved.values() for n in named}
    missing = sorted((wanted or set()) - boxed)
    if missing:
        raise LabelError(f"--objects: no box in --boxes for {', '.join(missing)}")
    return {f: named for f, named in resolved.items() if named}


def label_frames(frames_dir: Path, camera: CameraFile, boxes: dict[str, dict[str, Box]],
                 catalog: Catalog, starts: int = 200, seed: int = 0,
                 on_instance: Callable[[], None] = lambda: None) -> Iterator[LabelledFrame]:
    """Each frame of ``boxes`` (full names) annotated; ``on_instance`` is called after each
    object (for a progress bar)."""
    assets = [catalog.get(n) for named in boxes.values() for n in named]
    silhouettes = Silhouettes({a.class_id: a for a in assets})
    try:
        for frame_id, named in boxes.items():
            frame = read_frame(frames_dir, frame_id, camera)
            plane = support_plane(frame, seed)
            instances = []
            for name, box in named.items():
                instances.append(label_instance(frame, box, catalog.get(name), plane,
                                                silhouettes, starts, seed))
                on_instance()
            yield LabelledFrame(frame, plane, instances)
    finally:
        silhouettes.close()


def label_instance(frame: RealFrame, box: Box, asset: Asset, plane: Plane,
                   silhouettes: Silhouettes, starts: int, seed: int) -> InstanceLabel:
    """One object's fit, residual, masks and gt info."""
    segment = object_segment(frame, box, plane, asset.diameter)
    if np.count_nonzero(segment) < 50:
        raise LabelError(f"--boxes frame {frame.frame_id} object {asset.name}: fewer than 50 "
                         "pixels with depth above the support in the box")
    depth_of = ModelDepth(frame.camera, asset)
    try:
        fit = fit_pose(frame, segment, asset, depth_of, starts, seed)
        model_depth = depth_of(fit.pose)
    finally:
        depth_of.close()
    visible = visible_mask(frame.depth, model_depth, frame.camera)
    measured = visible & (frame.depth > 0)
    residual = float(np.median(np.abs(frame.depth - model_depth)[measured])) \
        if measured.any() else float("inf")
    whole = silhouettes.counts(frame.camera, [asset.class_id], fit.pose[None], keep_masks=False)
    return InstanceLabel(frame.frame_id, box, asset, fit, residual,
                         gt_info(frame.depth, model_depth, whole, visible), model_depth > 0,
                         visible)


def _resolve(catalog: Catalog, name: str, where: str) -> str:
    try:
        return catalog.resolve(name)
    except ValueError as exc:
        raise LabelError(f"{where}: {exc}") from None
