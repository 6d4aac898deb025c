"""One class table for the built-ins and the models of ``--assets``: every object has its own
class id (docs/format.md, "Class ids").

- A YCB-Video ``models/`` folder: a model named as a YCB-Video object replaces the built-in of
  that class (same name, same id); any other model gets a fresh id from 22 (the loader).
- A BOP models folder: a model that is a YCB-Video object replaces the built-in of that class
  and keeps its BOP name (``obj_000015``), which the YCB-Video name and alias then resolve to;
  any other gets a fresh id after those already taken. A BOP model is a YCB-Video object by
  name, from ``class_names.json`` beside the models (our exports write it), or by its dataset's
  numbering: BOP's release of YCB-Video (a dataset folder named ``ycbv``) numbers its objects as
  YCB-Video's classes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

from sim.assets.asset import Asset, AssetError
from sim.core.ycbv_classes import FIRST_EXTRA_ID, YCBV_CLASSES, YCBV_IDS

#: our exports' obj_id -> object name, beside models_info.json
CLASS_NAMES = "class_names.json"
#: the dataset name of BOP's release of YCB-Video (its folder: ycbv/models)
BOP_YCBV = "ycbv"


@dataclass(frozen=True)
class ClassTable:
    """The loaded models with their class ids, and the built-ins they replace (YCB-Video name
    -> the name of the model that replaces it)."""

    assets: list[Asset]
    replaces: dict[str, str]


def bop_ycbv_names(models_dir: Path) -> dict[int, str]:
    """BOP obj_id -> YCB-Video name of the objects of a BOP models folder that are YCB-Video
    objects: by ``class_names.json``, else all 21 when the dataset is BOP's ``ycbv``."""
    names_file = models_dir / CLASS_NAMES
    if names_file.exists():
        try:
            names = {int(k): str(v) for k, v in json.loads(names_file.read_text()).items()}
        except (OSError, ValueError, AttributeError) as exc:
            raise AssetError(f"{names_file}: expected an object of obj_id -> name ({exc})") \
                from exc
        return {i: n for i, n in names.items() if n in YCBV_IDS}
    if models_dir.resolve().parent.name == BOP_YCBV:
        return dict(YCBV_CLASSES)
    return {}


def class_table(loaded: list[Asset], models_dir: Path, bop: bool) -> ClassTable:
    """Class ids for the models of ``models_dir`` (as the loader gave them: a YCB-Video
    folder's already final, a BOP folder's their obj_ids) that share none with each other or
    with the built-ins they do not replace."""
    if not bop:
        return ClassTable(loaded, {})
    ycbv = bop_ycbv_names(models_dir)
    assets, replaces = [], {}
    next_id = FIRST_EXTRA_ID
    for asset in sorted(loaded, key=lambda a: a.class_id):
        name = ycbv.get(asset.class_id)
        if name is not None:
            assets.append(replace(asset, class_id=YCBV_IDS[name]))
            replaces[name] = asset.name
        else:
            assets.append(replace(asset, class_id=next_id))
            next_id += 1
    ids = [a.class_id for a in assets]
    if len(set(ids)) != len(ids):
        raise AssetError(f"--assets {models_dir}: {CLASS_NAMES} gives two models one YCB-Video "
                         "class")
    return ClassTable(assets, replaces)
