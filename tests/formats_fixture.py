"""A dataset in the shard contract, one rendered frame per shard, at chosen cameras: real
renders of built-in objects placed by hand (no physics), so that many shards cost little.

Each frame: the drill, a banana partly in front of it, and a mug cut by the right image border
(truncated), all rows of the frame in the instance table as sim-generate writes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from sim.annotate.views import Appearance, SceneViews
from sim.assets import load_catalog
from sim.core.camera import Intrinsics
from sim.dataset.shards import ShardWriter, shard_name
from sim.generate.config import GenerateConfig
from sim.generate.shard import control_columns, shard_attrs
from sim.render.renderer import Renderer
from tests.helpers import hand_scene

#: A camera of neither YCB-Video kind (0 in ``cameras``).
OTHER_CAMERA = Intrinsics(600.0, 600.0, 320.0, 240.0)
#: the shards' camera names of the codes
CAMERA_NAMES = {0: "file", 1: "ycbv1", 2: "ycbv2"}
OBJECTS = ("035_power_drill", "011_banana", "025_mug")


def camera_of(code: int) -> Intrinsics:
    return OTHER_CAMERA if code == 0 else Intrinsics.ycbv(code)


def frame_poses(k: int) -> list[np.ndarray]:
    """World (= camera) poses of the three objects in frame k."""
    rng = np.random.default_rng(k)
    poses = []
    for centre in ((0.0, 0.0, 0.75), (0.03, 0.03, 0.55), (0.27, -0.05, 0.8)):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        T[:3, 3] = np.add(centre, rng.uniform(-0.01, 0.01, 3))
        poses.append(T)
    return poses


def write_hand_dataset(out: Path, cameras: list[int], amodal: bool = False) -> Path:
    """Shard k = one frame seen by YCB-Video camera ``cameras[k]`` (1, 2; 0 = OTHER_CAMERA)."""
    out.mkdir(parents=True)
    catalog = load_catalog(None)
    assets = [catalog.get(n) for n in OBJECTS]
    config = GenerateConfig(frames=len(cameras), frames_per_shard=1, out=str(out))
    renderers = {c: Renderer(camera_of(c)) for c in set(cameras)}
    try:
        for k, code in enumerate(cameras):
            K = camera_of(code)
            views = SceneViews(renderers[code], Appearance(amodal=amodal))
            views.load(hand_scene(assets, frame_poses(k)))
            view = views.render(np.eye(4))
            view.instances.update(control_columns(view))
            writer = ShardWriter(out / shard_name(k), 1,
                                 shard_attrs(config, (K.width, K.height), catalog, k),
                                 (K.height, K.width), ("rgb", "depth", "instance"))
            writer.write_frame(0, CAMERA_NAMES[code], K.K,
                               {"rgb": view.rgb, "depth": view.depth, "instance": view.instance},
                               view.instances, amodal=view.amodal)
            writer.commit({"shard": k})
    finally:
        for r in renderers.values():
            r.close()
    classes = {catalog.get(n).class_id: catalog.get(n).name for n in catalog.names}
    (out / "manifest.json").write_text(json.dumps(
        {"config": config.data_config(), "classes": classes, "frames": len(cameras)}))
    return out
