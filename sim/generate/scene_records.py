"""A shard's frames as scene records (sim/dataset/scene_file.py), and scenes back from them.

``SceneRecorder`` collects, while a shard is generated, each settled scene and every view of
it (camera, occluder placed, level asked for, lights); ``scene_from_record`` rebuilds the
settled Scene from its record, with no physics and no random draw.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from sim.assets import Asset, Catalog
from sim.dataset.scene_file import PlacedRecord, SceneRecord, ViewRecord, noise_to_list
from sim.scene.clutter import Scene, SupportBox

if TYPE_CHECKING:  # the renderer's types: the driver writes scene files without importing it
    from sim.annotate.views import View
    from sim.control.controller import PlacedOccluder


class MadeFrame(NamedTuple):
    """One frame as made: the scene and camera (by name) it is a view of, the view, the O level
    asked for (None: not controlled), the views tried, and the occluder placed for it."""

    scene: Scene
    camera: str
    view: View
    level: float | None = None
    attempts: int = 1
    occluder: PlacedOccluder | None = None


class SceneRecorder:
    """The scene records of one shard, in frame order: ``add`` each frame as it is written."""

    def __init__(self, shard: int, first_frame: int):
        self.shard, self.first_frame = shard, first_frame
        self._scenes: list[tuple[Scene, list[ViewRecord]]] = []
        self._assets: dict[str, Asset] = {}  # every object seen, occluders included

    def add(self, i: int, made: MadeFrame) -> None:
        """Frame i of the shard."""
        if not self._scenes or self._scenes[-1][0] is not made.scene:
            self._scenes.append((made.scene, []))
        occ, view = made.occluder, made.view
        self._assets.update({a.name: a for a in made.scene.objects})
        if occ is not None:
            self._assets[occ.asset.name] = occ.asset
        self._scenes[-1][1].append(ViewRecord(
            self.first_frame + i, made.camera, view.T_world_cam,
            None if occ is None else PlacedRecord(occ.asset.name, occ.pose, occ.placement),
            made.level, made.attempts,
            None if view.lights is None else view.lights.to_list(),
            None if view.noise_state is None else noise_to_list(view.noise_state)))

    def records(self) -> list[SceneRecord]:
        return [scene_record(self.shard, scene, views) for scene, views in self._scenes]

    def models(self) -> dict[str, str]:
        """Every object of the recorded scenes and occluders -> its model digest."""
        return {n: a.model_digest() for n, a in sorted(self._assets.items())}


def scene_record(shard: int, scene: Scene, views: list[ViewRecord]) -> SceneRecord:
    support = np.array([np.concatenate([b.size, b.centre]) for b in scene.support], np.float64)
    return SceneRecord(shard, scene.kind, support, tuple(float(x) for x in scene.support_rgb),
                       tuple(a.name for a in scene.objects), np.asarray(scene.poses, np.float64),
                       np.asarray(scene.is_target, bool), int(scene.left_bin),
                       int(scene.settle_steps), tuple(views))


def scene_from_record(record: SceneRecord, catalog: Catalog) -> Scene:
    """The settled Scene a record describes, its objects from ``catalog``."""
    return Scene(objects=[catalog.get(n) for n in record.names], poses=record.poses.copy(),
                 is_target=record.is_target.copy(),
                 support=[SupportBox(b[:3].copy(), b[3:].copy()) for b in record.support],
                 support_rgb=record.support_rgb, kind=record.kind,
                 settle_steps=record.settle_steps, left_bin=record.left_bin)

