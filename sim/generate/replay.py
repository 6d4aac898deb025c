"""Replay a scene file (sim/dataset/scene_file.py): render exactly its scenes and views.

``sim-generate --scenes FILE --out DIR`` makes the dataset FILE describes with no physics and no
random draw of scenes, views or occluders: each scene's settled poses, each view's camera, the
occluder placed for it, its lights and its depth noise's generator state come from the file.
So the poses and instance tables are the same on any machine; only pixels may differ, by the
rasteriser's rounding (docs/design.md, "Scenes that travel").
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path

from sim.annotate.views import Appearance, SceneViews
from sim.assets import AssetError, Catalog, load_catalog
from sim.control.controller import PlacedOccluder
from sim.core.errors import ConfigError
from sim.dataset.scene_file import SceneFile, noise_from_list, read_scene_file
from sim.generate.config import GenerateConfig, build_config
from sim.generate.scene_records import MadeFrame, scene_from_record
from sim.render.renderer import Lights


def replay_config(path: str | Path, out: str | Path, workers: int | None = None,
                  compression: str | None = None, assets: str | None = None) -> GenerateConfig:
    """The config that replays the scene file at ``path`` into ``out``: the one it records,
    with this run's ``workers``, ``compression`` and ``assets`` folder (the objects' models, by
    default the folder recorded). ConfigError naming ``--scenes`` when the file is unreadable or
    an object's installed model differs from the one its scenes were made with."""
    scenes = read_scene_file(path)
    header = scenes.header
    options = dict(header["config"])
    if assets is not None:
        options["assets"] = assets
    elif options.get("assets") and not Path(options["assets"]).is_dir():
        raise ConfigError(f"--scenes {path}: its objects were loaded from {options['assets']}, "
                          "not a folder here; give that models folder with --assets")
    options.update(frames=header["frames"], frames_per_shard=header["frames_per_shard"],
                   out=str(out), scenes=str(Path(path).resolve()))
    check_models(scenes, load_catalog(options.get("assets")), path)
    camera = options.get("camera")
    if isinstance(camera, dict):  # a camera file, recorded by its intrinsics
        Path(out).mkdir(parents=True, exist_ok=True)
        camera_file = Path(out) / "camera.json"
        camera_file.write_text(json.dumps(camera))
        options["camera"] = str(camera_file)
    return build_config(options, {"workers": workers, "compression": compression})


def check_models(scenes: SceneFile, catalog: Catalog, path: str | Path) -> None:
    """ConfigError naming the first object of the file that is not installed, or whose
    installed model's digest differs from the file's."""
    for name, digest in sorted(scenes.header["models"].items()):
        try:
            asset = catalog.get(name)
        except (AssetError, KeyError):
            raise ConfigError(f"--scenes {path}: object {name} is not installed (give its "
                              "models folder with --assets)") from None
        if asset.model_digest() != digest:
            raise ConfigError(f"--scenes {path}: object {name}: the installed model (digest "
                              f"{asset.model_digest()}) is not the one its scenes were made "
                              f"with ({digest})")


@lru_cache(maxsize=1)
def _scene_file(path: str) -> SceneFile:
    return read_scene_file(path)


def replayed_frames(config: GenerateConfig, k: int, catalog: Catalog,
                    views: dict[str, SceneViews], look: Appearance) -> Iterator[MadeFrame]:
    """Shard k's frames as ``config.scenes`` records them, rendered by ``views`` (one per
    camera name) with the appearance ``look``, whose depth noise generator is set to each
    view's recorded state."""
    for record in _scene_file(config.scenes).shard(k):  # checked by read_scene_file
        scene = scene_from_record(record, catalog)
        for v in record.views:
            scene_views = views[v.camera]
            if scene_views.scene is not scene:
                scene_views.load(scene)
            occluder = None if v.occluder is None else PlacedOccluder(
                catalog.get(v.occluder.name), v.occluder.pose, v.occluder.placement)
            if v.noise is not None and look.noise_rng is not None:
                look.noise_rng.bit_generator.state = noise_from_list(list(v.noise))
            extra = [] if occluder is None else [(occluder.asset, occluder.pose)]
            view = scene_views.render(v.T_world_cam, extra,
                                      None if v.lights is None else Lights.from_list(v.lights))
            yield MadeFrame(scene, v.camera, view, v.level, v.attempts, occluder)
