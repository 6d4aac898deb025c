"""Training segments from a BOP dataset split (``learn-train --bop ROOT --split train_pbr``).

Items are the annotated instances of one object whose visible part (``mask_visib``) has at
least ``min_points`` pixels with depth (``px_count_visib`` and ``px_count_valid`` of
scene_gt_info.json) and whose O = 1 - visib_fract (BOP's truncation-aware O) is in the
``occlusion`` range. The points are the visible mask's depth pixels, back-projected; the model
frame and symmetries are the BOP models' (``ROOT/models``), which are not the original
YCB-Video frames: checkpoints keep the two apart (learn/checkpoint.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from learn.data import DataError, SegmentDataset, SegmentOptions
from learn.segments import Augment, image_segment, visible_points
from sim.formats.bop_reader import BOPSplit, bop_object_id, load_models


class BOPSegments(SegmentDataset):
    """Visible segments of one object in a BOP split; ``scenes``: the scene ids to use."""

    def __init__(self, root: str | Path, split: str, object_name: str,
                 options: SegmentOptions, augment: Augment, scenes: list[int] | None = None):
        super().__init__(options, augment)
        self.data = BOPSplit(root, split)
        obj_id = bop_object_id(object_name)
        models = load_models(root)
        if obj_id not in models:
            raise DataError(f"--object {object_name}: no obj_{obj_id:06d}.ply in {root}/models")
        self.asset = models[obj_id]
        self.asset_source = f"bop:{Path(root).resolve()}"
        lo, hi = options.occlusion
        keep = set(self.data.scenes if scenes is None else scenes)
        self.items = [i for i in self.data.instances(obj_id) if i.scene_id in keep
                      and min(i.info["px_count_visib"], i.info["px_count_valid"])
                      >= options.min_points and lo <= 1.0 - i.info["visib_fract"] <= hi]
        if not self.items:
            raise DataError(f"--bop {root} --split {split}: no segments of obj_{obj_id:06d} "
                            f"with at least {options.min_points} points and occlusion in "
                            f"[{lo}, {hi}]")

    def read(self, index: int, rng: np.random.Generator):
        inst = self.items[index]
        depth = self.data.depth_m(inst.scene_id, inst.im_id)
        K, _ = self.data.camera(inst.scene_id, inst.im_id)
        mask = self.data.mask_visib(inst)
        if self.augment.needs_images:
            pts = image_segment(mask, depth, K, self.augment, rng, self.options.points)
        else:
            pts = visible_points(mask, depth, K)
        if len(pts) == 0:
            raise DataError(f"{self.data.dir}/{inst.frame_id} gt {inst.gt_id}: empty segment "
                            "(its mask_visib has no depth)")
        points, label = self.finish(pts, inst.pose, rng)
        return points, label, {"source": f"{inst.frame_id}:{inst.gt_id}",
                               "occlusion": 1.0 - float(inst.info["visib_fract"]),
                               "index": index}


def bop_datasets(config) -> tuple[BOPSegments, BOPSegments | None]:
    """Train and validation sets of a TrainConfig with ``bop``, split by scene."""
    from learn.data import split_by_group

    d = config.data
    scenes = BOPSplit(d.bop, d.split).scenes
    train, val = split_by_group(scenes, d.val_fraction, config.seed)
    train_set = BOPSegments(d.bop, d.split, d.object, config.options, config.augment.build(),
                            train)
    train_set.limit(d.limit)
    val_set = (BOPSegments(d.bop, d.split, d.object, config.options, Augment(), val)
               if val else None)
    return train_set, val_set
