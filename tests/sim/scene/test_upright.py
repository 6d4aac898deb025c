"""Upright placement (sim/scene/upright.py): objects start on their base at a random yaw, just
above the support or on what was set down before, and most tall ones still stand once settled."""

import numpy as np
import pytest

from sim.assets import load_catalog
from sim.assets.extent import base_pose, down_directions
from sim.scene.clutter import SceneConfig, build_scene
from sim.scene.physics import Physics
from sim.scene.upright import Obstacles, upright_poses
from tests.helpers import box_asset


def standing(asset, pose: np.ndarray, degrees: float = 15.0) -> bool:
    """Whether the object's base faces the world's down to ``degrees``."""
    down = down_directions(base_pose(asset)[None])[0]
    return bool(pose[:3, :3] @ down @ [0.0, 0.0, -1.0] >= np.cos(np.radians(degrees)))


def test_a_box_starts_on_its_base_just_above_the_support_and_beside_the_others():
    tall = box_asset((0.05, 0.08, 0.2), name="upright_box")
    poses = upright_poses([tall] * 3, np.array([0.4, 0.4]), np.random.default_rng(0))
    for T in poses:
        assert standing(tall, T, degrees=1e-6)
        hull = np.vstack(tall.collision) @ T[:3, :3].T + T[:3, 3]
        assert hull[:, 2].min() == pytest.approx(0.002)  # the clearance above z = 0
        assert np.all(np.abs(hull[:, :2]) < 0.4)
    d = np.linalg.norm(poses[:, None, :2, 3] - poses[None, :, :2, 3], axis=2)
    assert d[np.triu_indices(3, 1)].min() > 2 * np.hypot(0.025, 0.04)  # footprints apart


def test_without_room_an_object_starts_on_top_of_the_others():
    tall = box_asset((0.05, 0.08, 0.2), name="upright_box")
    under = Obstacles.none().add(np.zeros(2), 0.5, 0.3)  # a wide stack 0.3 m high
    T = upright_poses([tall], np.array([0.2, 0.2]), np.random.default_rng(1), under)[0]
    hull = np.vstack(tall.collision) @ T[:3, :3].T + T[:3, 3]
    assert hull[:, 2].min() == pytest.approx(0.3 + 0.01)  # the gap above its top


def test_settled_mustard_bottles_and_cracker_boxes_mostly_stand():
    catalog = load_catalog()
    up = {"006_mustard_bottle": [], "003_cracker_box": []}
    with Physics() as physics:
        for k in range(8):
            config = SceneConfig(targets=tuple(up), placement="upright")
            scene = build_scene(catalog, config, np.random.default_rng([3, k]), physics)
            for asset, pose in zip(scene.objects, scene.poses):
                if asset.name in up:
                    up[asset.name].append(standing(asset, pose))
    for name, stood in up.items():
        assert len(stood) >= 6 and np.mean(stood) >= 0.8, (name, stood)


def test_the_default_placement_drops_as_before():
    """The poses of a small scene as the generator settled it before --placement (measured
    on this code base's machine, 2026-12-22): drop is unchanged."""
    from scipy.spatial.transform import Rotation

    config = SceneConfig(targets=("006_mustard_bottle",), distractors=(2, 2), support="table")
    assert config.placement == "drop"
    scene = build_scene(load_catalog(), config, np.random.default_rng(11))
    assert [a.name for a in scene.objects] == [n for n, _, _ in DROPPED_BEFORE]
    for T, (_, t, rotvec) in zip(scene.poses, DROPPED_BEFORE):
        np.testing.assert_allclose(T[:3, 3], t, atol=1e-5)
        np.testing.assert_allclose(Rotation.from_matrix(T[:3, :3]).as_rotvec(), rotvec,
                                   atol=1e-5)


DROPPED_BEFORE = [
    ("006_mustard_bottle", [0.133028, 0.078876, 0.029488], [1.535011, 0.952301, -1.524896]),
    ("024_bowl", [-0.09217, 0.15251, 0.02749], [-3.135797, 0.190731, -7e-06]),
    ("025_mug", [0.219996, -0.15868, 0.032238], [1.620862, 0.042285, -0.750022]),
]


def test_an_upright_scene_is_the_same_for_the_same_seed():
    config = SceneConfig(targets=("mustard",), distractors=(4, 4), support="bin",
                         placement="upright")
    a, b = (build_scene(load_catalog(), config, np.random.default_rng(5)) for _ in range(2))
    assert [x.name for x in a.objects] == [x.name for x in b.objects]
    np.testing.assert_array_equal(a.poses, b.poses)
