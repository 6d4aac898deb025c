"""The one reader of a shard's instance table (docs/format.md), and what is read from it.

Every module that needs instance rows reads them here: one row per instance and frame, columns
as in the shard contract (``frame``, ``instance_id``, ``class_id``, ``pose``, ``occlusion``,
``is_target``, ...). The ragged ``points`` column is left out unless asked for by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np

from sim.dataset.shards import open_shard

#: the occluder a controlled frame used, as ``frame_occluders`` names it
OCCLUDERS = ("none", "resting", "floating")


def read_instances(h5: h5py.File, columns: Sequence[str] | None = None
                   ) -> dict[str, np.ndarray]:
    """Columns of an open shard's instance table, each (N, ...) over its N rows: ``columns``
    in that order (KeyError for one the shard lacks), or every column but ``points``."""
    table = h5["instances"]
    names = [k for k in table if k != "points"] if columns is None else list(columns)
    return {k: table[k][:] for k in names}


def frame_occluders(table: dict[str, np.ndarray]) -> dict[int, str]:
    """frame -> ``none``, ``resting`` or ``floating``: the occluder occlusion control placed
    for the frame (instance columns ``placed_occluder``, ``floating_occluder``); empty when the
    dataset does not record them."""
    if "placed_occluder" not in table:
        return {}
    out = {int(f): "none" for f in table["frame"]}
    for r in np.flatnonzero(table["placed_occluder"]):
        out[int(table["frame"][r])] = "floating" if table["floating_occluder"][r] else "resting"
    return out


def target_occlusion(dataset: Path, with_occluders: bool = False):
    """(n,) stored occlusion of every target instance of a dataset folder's shards; with
    ``with_occluders`` also the (n,) occluder of each target's frame ("" when not recorded)."""
    values, modes = [], []
    for path in sorted(Path(dataset).glob("shard-*.h5")):
        with open_shard(path) as h5:
            t = read_instances(h5)
        target = t["is_target"]
        values.append(t["occlusion"][target])
        occluders = frame_occluders(t)
        modes += [occluders.get(int(f), "") for f in t["frame"][target]]
    o = np.concatenate(values) if values else np.zeros(0)
    return (o, np.array(modes, dtype=object)) if with_occluders else o
