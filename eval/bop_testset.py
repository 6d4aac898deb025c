"""The test set of a BOP dataset split (``eval-run --bop ROOT --split test``): the visible
segments (``mask_visib``) of one object with ground-truth translation or the segment centroid,
O as BOP defines it (``trunc``: 1 - visib_fract) or as the paper does (``inframe``, rendered),
restricted to a targets file's images when given (``test_targets_bop19.json``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eval.bop_model import BOPObject
from eval.testsets import BOPInstanceRef, Case, TestSet
from learn.checkpoint import ObjectIdentity
from learn.data import DataError
from learn.segments import centroid, visible_points
from sim.formats.bop_reader import BOPSplit, bop_object_id, load_models, read_targets


def bop_test_set(root: str | Path, split: str, object_name: str,
                 targets: str | Path | None = None, translation: str = "gt",
                 occlusion: str = "trunc") -> TestSet:
    if translation not in ("gt", "centroid"):
        raise DataError(f"--translation {translation}: BOP data has gt or centroid")
    data = BOPSplit(root, split)
    obj_id = bop_object_id(object_name)
    models = load_models(root)
    if obj_id not in models:
        raise DataError(f"--object {object_name}: no obj_{obj_id:06d}.ply in {root}/models")
    chosen = read_targets(targets) if targets is not None else None
    instances = data.instances(obj_id, chosen)
    occ = data.occlusion(instances, occlusion, models)
    skipped = {"not segmented": 0}
    cases = []
    for inst, o in zip(instances, occ):
        K, _ = data.camera(inst.scene_id, inst.im_id)
        depth = data.depth_m(inst.scene_id, inst.im_id)
        pts = visible_points(data.mask_visib(inst), depth, K).astype(np.float64)
        if len(pts) == 0:
            skipped["not segmented"] += 1
            continue
        t = inst.pose[:3, 3] if translation == "gt" else centroid(pts)
        ref = BOPInstanceRef(data.root, split, inst.scene_id, inst.im_id, inst.gt_id)
        cases.append(Case(ref, float(o), pts, np.asarray(t, float), inst.pose, K=K,
                          size=(depth.shape[1], depth.shape[0]),
                          bop_id=(inst.scene_id, inst.im_id, inst.gt_id)))
    asset = models[obj_id]
    identity = ObjectIdentity.of_asset(asset, f"bop:{Path(root).resolve()}")
    return TestSet(cases, identity, asset.model_points, skipped,
                   f"BOP {root} ({split}{', targets ' + str(targets) if targets else ''}, "
                   f"O {occlusion}, translation {translation})", BOPObject.of_bop(root, asset))
