"""BOP's visible-surface test and ground-truth info, as bop_toolkit computes them for real test
images (``bop_toolkit_lib/visibility.py`` ``estimate_visib_mask_gt`` in mode ``bop19``;
its ``calc_gt_info.py`` script).

The test compares distance images (the distance to the camera centre, not z-depth:
``misc.depth_im_to_dist_im_fast``): a pixel of the rendered model is visible where the real
distance is missing (0) or not nearer than the model's by more than ``delta`` (15 mm in
calc_gt_info). So a sensor's hole on the object counts as visible, an occluder in front
does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.annotate.occlusion import SilhouetteCounts, mask_box
from sim.core.camera import Intrinsics
from sim.formats.bop_writer import NO_BOX, bop_box

DELTA = 0.015  # metres: calc_gt_info's tolerance (15 mm)


def distance_image(depth: np.ndarray, camera: Intrinsics) -> np.ndarray:
    """(H, W) z-depth -> (H, W) float32 distance to the camera centre (same unit; 0 stays 0)."""
    v, u = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
    ray = np.sqrt(((u - camera.cx) / camera.fx) ** 2 + ((v - camera.cy) / camera.fy) ** 2 + 1.0)
    return (depth * ray).astype(np.float32)


def visible_mask(real_depth: np.ndarray, model_depth: np.ndarray, camera: Intrinsics,
                 delta: float = DELTA) -> np.ndarray:
    """(H, W) bool: the model's visible surface (``bop19``). Depths: (H, W) z-depth, metres,
    0 = none; ``model_depth`` the model rendered alone at its pose."""
    real, model = distance_image(real_depth, camera), distance_image(model_depth, camera)
    return ((model - real <= delta) | (real == 0)) & (model > 0)


@dataclass(frozen=True)
class GTInfo:
    """One instance's entry of scene_gt_info.json (calc_gt_info's fields and rules)."""

    px_count_all: int
    px_count_valid: int
    px_count_visib: int
    bbox_obj: list[int]
    bbox_visib: list[int]

    @property
    def visib_fract(self) -> float:
        return self.px_count_visib / self.px_count_all if self.px_count_all > 0 else 0.0

    def to_json(self) -> dict:
        return {"bbox_obj": self.bbox_obj, "bbox_visib": self.bbox_visib,
                "px_count_all": self.px_count_all, "px_count_valid": self.px_count_valid,
                "px_count_visib": self.px_count_visib, "visib_fract": self.visib_fract}


def gt_info(real_depth: np.ndarray, model_depth: np.ndarray, whole: SilhouetteCounts,
            visible: np.ndarray) -> GTInfo:
    """calc_gt_info's entry. real_depth, model_depth: (H, W) z-depth (metres); whole: the
    model's silhouette counts (one instance) on calc_gt_info's canvas three times the image
    (``full_px_trunc``, ``bbox_trunc``); visible: (H, W) bool, ``visible_mask``. Boxes are
    bop_toolkit's ``misc.calc_2d_bbox``, -1s when nothing is visible, as there."""
    visib = int(visible.sum())
    return GTInfo(
        px_count_all=int(whole.full_px_trunc[0]),
        px_count_valid=int(np.count_nonzero(real_depth[model_depth > 0] > 0)),
        px_count_visib=visib,
        bbox_obj=bop_box(whole.bbox_trunc[0]) if visib else list(NO_BOX),
        bbox_visib=bop_box(mask_box(visible)) if visib else list(NO_BOX))
